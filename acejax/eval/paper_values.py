"""The paper's reported figures, for comparing our tables with its Δs (issue 17).

Transcribed from ``shared/paper/ace-paper.tex`` (GPT-4o as the VLM throughout):

- Table 1 (``tab:aeqa_main``): A-EQA 184-subset; of its rows, blind GPT-4o (LLM-Match only)
  and ACE have offline analogues (the others are published methods).
- Table 2 (``tab:hm3dovon_main``): HM3D-OVON; ACE.
- Table 3 (``tab:goat_full_subset``): GOAT-Bench 278-subset; ACE, with Baseline-1 and -2 from
  Table 5, which reports them on the same subset with the same VLM (ACE's Δ to Baseline-2 is
  the difference of the printed values).
- Table 4 (``tab:ablation_aeqa_components``): A-EQA 41-subset, LLM-Match and LLM-Match SPL.
- Table 5 (``tab:ablation_goat_components``): GOAT-Bench 278-subset, SR and SPL (DP = EVPLV).
- Table 6 (``tab:evp_bbox_comparison``): GOAT-Bench 278-subset, ACE w. bbox against ACE.
- Table 7 (``tab:vlm_replacement``): ACE with each VLM, A-EQA 184-subset and GOAT-Bench
  278-subset (:data:`VLM_REPLACEMENT`).

Each row keeps the value and the Δ the paper prints (a printed Δ can differ by 0.1 from the
difference of two printed values through rounding); Δ follows the paper's rule, which
:mod:`acejax.eval.ablation` shares: progressive rows against the adjacent previous row,
leave-one-out rows against full ACE, ACE w. bbox against ACE. Keys are
``acejax.run.methods`` configuration names; metrics are ``acejax.eval.summary`` names, in
percent.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class PaperTable:
    """One of the paper's tables: its label in the source, benchmark, our task and metrics,
    and per configuration {metric: (value, Δ or None)}."""

    label: str
    benchmark: str
    task: str
    metrics: tuple[str, str]
    rows: dict[str, dict[str, tuple[float, float | None]]]


def _rows(metrics, table) -> dict:
    return {name: {m: v for m, v in zip(metrics, cells)} for name, cells in table.items()}


_EQA = ("llm_match", "llm_match_spl")
_NAV = ("sr", "spl")

MAIN: dict[int, PaperTable] = {
    1: PaperTable("tab:aeqa_main", "A-EQA 184-subset", "eqa", _EQA, _rows(_EQA, {
        "blind": ((35.9, None),),  # GPT-4o from the question alone; no SPL printed
        "ace": ((60.4, None), (50.2, None)),
    })),
    2: PaperTable("tab:hm3dovon_main", "HM3D-OVON", "ovon", _NAV, _rows(_NAV, {
        "ace": ((54.4, None), (32.8, None)),
    })),
    3: PaperTable("tab:goat_full_subset", "GOAT-Bench 278-subset", "goat", _NAV, _rows(_NAV, {
        "baseline-1": ((68.8, None), (41.7, None)),  # Table 5
        "baseline-2": ((69.3, +0.5), (43.2, +1.5)),  # Table 5
        "ace": ((76.3, +7.0), (50.5, +7.3)),  # Δ not printed: 76.3-69.3, 50.5-43.2
    })),
}

ABLATIONS: dict[int, PaperTable] = {
    4: PaperTable("tab:ablation_aeqa_components", "A-EQA 41-subset", "eqa", _EQA, _rows(_EQA, {
        "baseline-1": ((51.4, None), (35.1, None)),
        "baseline-2": ((51.4, +0.0), (37.2, +2.1)),
        "dp-no-verify": ((53.1, +1.7), (39.9, +2.7)),
        "dp": ((56.5, +3.4), (41.8, +1.9)),
        "dp+ahs": ((57.6, +1.1), (41.1, -0.7)),
        "dp+ahs+vfr": ((59.3, +1.7), (44.8, +3.7)),
        "ace": ((61.6, +2.3), (47.2, +2.4)),
        "no-dp": ((55.2, -6.4), (42.0, -5.2)),
        "no-ahs": ((59.9, -1.7), (46.1, -1.1)),
        "no-vfr": ((60.6, -1.0), (43.3, -3.9)),
        "no-hlp": ((59.3, -2.3), (44.8, -2.4)),
    })),
    5: PaperTable("tab:ablation_goat_components", "GOAT-Bench 278-subset", "goat", _NAV,
                  _rows(_NAV, {
                      "baseline-1": ((68.8, None), (41.7, None)),
                      "baseline-2": ((69.3, +0.5), (43.2, +1.5)),
                      "dp-no-verify": ((70.5, +1.2), (44.1, +0.9)),
                      "dp": ((72.9, +2.4), (45.4, +1.3)),
                      "dp+ahs": ((75.7, +2.8), (47.6, +2.2)),
                      "dp+ahs+vfr": ((76.0, +0.3), (49.9, +2.3)),
                      "ace": ((76.3, +0.3), (50.5, +0.6)),
                      "no-dp": ((73.0, -3.3), (47.1, -3.4)),
                      "no-ahs": ((73.6, -2.7), (47.9, -2.6)),
                      "no-vfr": ((76.1, -0.2), (48.4, -2.1)),
                      "no-hlp": ((76.0, -0.3), (49.9, -0.6)),
                  })),
    6: PaperTable("tab:evp_bbox_comparison", "GOAT-Bench 278-subset", "goat", _NAV,
                  _rows(_NAV, {
                      "ace-bbox": ((74.2, -2.1), (47.7, -2.8)),  # Δ not printed: 74.2-76.3
                      "ace": ((76.3, None), (50.5, None)),
                  })),
}


# Table 7: (our task, model as priced by acejax.perception.pricing) -> (LLM-Match or SR, SPL)
# of ACE with that VLM. Our rows are simulated presets priced as one of these models; which
# preset stands in for which model is the run's choice (``--vlm-set sim:weak@qwen3-vl-32b``).
VLM_REPLACEMENT: dict[tuple[str, str], tuple[float, float]] = {
    ("eqa", "qwen3-vl-32b"): (50.5, 37.7),
    ("eqa", "qwen3.5-27b"): (54.6, 45.8),
    ("eqa", "qwen3.5-35b"): (53.6, 49.7),
    ("eqa", "qwen3.5-397b"): (56.9, 53.4),
    ("eqa", "gpt-4o"): (60.4, 50.2),
    ("goat", "qwen3.5-397b"): (72.4, 51.1),
    ("goat", "gpt-4o"): (76.3, 50.5),
}


def paper_table(number: int, task: str) -> PaperTable | None:
    """The paper's version of our Table ``number`` on ``task``, if it reports one (its
    goal-oriented ablations are on GOAT-Bench only)."""
    t = MAIN.get(number) or ABLATIONS.get(number)
    return t if t is not None and t.task == task else None
