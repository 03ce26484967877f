"""Run summaries: metrics with bootstrap CIs per (configuration, task)."""

from acejax.eval.summary import in_episode_order, markdown, summarize


def _recs():
    out = []
    # LLM-Match SPL takes continuous values: resampled means do not fall on a coarse grid,
    # so a CI computed in another record order would differ
    for i, (score, eff) in enumerate(zip([5, 1, 3, 2, 4, 1, 5],
                                         [0.91, 0.13, 0.57, 0.33, 0.72, 0.05, 0.48])):
        m = (score - 1) / 4
        out.append({"job_id": f"ace/q{i}", "episode_id": f"q{i}", "config": "ace",
                    "config_index": 0, "task": "eqa", "llm_match": m, "llm_match_spl": m * eff,
                    "steps": 3 + i, "vlm": {"task_cue": 2}})
    for i, ok in enumerate([True, False, True]):
        out.append({"job_id": f"ace/g{i}", "episode_id": f"g{i}", "config": "ace",
                    "config_index": 0, "task": "goat", "steps": 10,
                    "subtasks": [{"success": ok, "spl": 0.5 * ok}, {"success": not ok, "spl": 0.0}],
                    "vlm": {"task_cue": 1, "fallbacks": 1}})
    return out


def test_summary_does_not_depend_on_the_order_episodes_finished_in():
    """The bootstrap resamples by position; records are put in episode order first, so runs
    with another batch size or in shards (other finishing orders) write the same summary."""
    recs = _recs()
    rows = summarize(recs)
    assert summarize(recs[::-1]) == rows
    assert summarize(recs[3:] + recs[:3]) == rows
    assert markdown(summarize(recs[::-1])) == markdown(rows)
    eqa = next(r for r in rows if r["task"] == "eqa")
    assert eqa["episodes"] == 7 and eqa["llm_match"] == round(100 * (14 / 4) / 7, 2)
    lo, hi = eqa["llm_match_ci"]
    assert lo < eqa["llm_match"] < hi
    goat = next(r for r in rows if r["task"] == "goat")
    assert goat["subtasks"] == 6 and goat["sr"] == 50.0 and goat["vlm_fallbacks"] == 3
    assert [r["episode_id"] for r in in_episode_order(recs[::-1])][:3] == ["g0", "g1", "g2"]
