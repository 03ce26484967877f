"""results/paper/: the paper's tables at paper scale, published from finished run folders.

    python experiments/paper_readme.py --publish runs/paper/table4-aeqa41 [--publish DIR[=NAME] ...]
    python experiments/paper_readme.py          # rewrite README.md from what results/paper holds

``--publish DIR`` copies the small outputs of a finished ``acejax ablate`` folder (with or
without ``--vlm-seeds``, or a ``--vlm-set`` Table 7) into ``results/paper/<name of DIR>/``
(``DIR=NAME``: into ``results/paper/NAME/``, replacing what that folder held): tables
(``*.md``, ``*.csv``, ``*.png``), ``tables.json`` (``table7.json``), the summary, each seed's
(backend's) ``run.json`` and a gzip of its ``episodes.jsonl`` when all of them together stay
under 5 MB (``gunzip -k`` them to re-run ``acejax analyze``). Then ``results/paper/README.md`` is rewritten: per table the command
that made it, suite, simulator seeds, wall time and device, the table itself and our Δs beside
the paper's; and one table of every Δ of every published table with the counts of agreeing
signs and of our CIs that exclude 0. Why a sign disagrees is for a person to write from the
analyses (``acejax analyze``), below the generated part: text after the marker line survives.
"""

from __future__ import annotations

import argparse
import gzip
import json
import shutil
from pathlib import Path

from acejax.eval.ablation import comparison_markdown, levels_markdown, table_markdown

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "results" / "paper"
MAX_EPISODES_BYTES = 5 * 1024 * 1024
KEEP = ("*.md", "*.csv", "*.png", "tables.json", "table7.json", "summary.json")
MARKER = "<!-- written by experiments/paper_readme.py above this line; notes below are kept -->"


def _seed_dirs(run: Path) -> list[Path]:
    """The run folders of a table: one per simulator seed, one per backend (Table 7), or the
    table's own folder."""
    dirs = sorted(run.glob("seed-*"), key=lambda p: int(p.name.split("-", 1)[1]))
    return dirs or sorted(p for p in run.glob("vlm/*") if p.is_dir()) or [run]


def _is_table(folder: Path) -> bool:
    return (folder / "tables.json").is_file() or (folder / "table7.json").is_file()


def publish(run: Path, dest_root: Path = PAPER, name: str | None = None) -> Path:
    """Copy the small outputs of ``run`` into ``dest_root/<run name>/``; returns that folder."""
    if not _is_table(run):
        raise SystemExit(f"paper_readme: {run} has no tables.json or table7.json (not a "
                         "finished acejax ablate)")
    dest = dest_root / (name or run.name)
    if name and dest.exists():
        shutil.rmtree(dest)  # an earlier version of this table: superseded, not mixed in
    dest.mkdir(parents=True, exist_ok=True)
    for pattern in KEEP:
        for f in run.glob(pattern):
            shutil.copy2(f, dest / f.name)
    packed = []
    for sd in _seed_dirs(run):
        sub = dest if sd == run else dest / sd.relative_to(run)
        sub.mkdir(parents=True, exist_ok=True)
        for name in ("run.json", "summary.json", "summary.md"):
            if (sd / name).is_file():
                shutil.copy2(sd / name, sub / name)
        if (sd / "episodes.jsonl").is_file():
            packed.append((sd / "episodes.jsonl", sub / "episodes.jsonl.gz"))
    blobs = [(dst, gzip.compress(src.read_bytes(), mtime=0)) for src, dst in packed]
    if sum(len(b) for _, b in blobs) <= MAX_EPISODES_BYTES:
        for dst, b in blobs:
            dst.write_bytes(b)
    return dest


def _command(folder: Path) -> str:
    """The invocation that built the tables (tables.json; without ``--resume``), else the first
    invocation of its first seed's run (run.json)."""
    doc = folder / ("tables.json" if (folder / "tables.json").is_file() else "table7.json")
    argv = json.loads(doc.read_text()).get("argv")
    if argv:
        return "acejax " + " ".join(argv)
    for sd in _seed_dirs(folder):
        if (sd / "run.json").is_file():
            prov = json.loads((sd / "run.json").read_text()).get("provenance", {})
            argv = prov.get("first", {}).get("argv") or prov.get("argv")
            if argv:
                return "acejax " + " ".join(argv)
    return "(not recorded)"


def _seeded(folder: Path) -> str:
    """Where a table's rows came from when its folder was seeded with earlier runs' records
    (experiments/seed_ablate_folder.py): those runs' time is not in the table's wall time."""
    parts = []
    for sd in _seed_dirs(folder):
        if not (sd / "run.json").is_file():
            continue
        prov = json.loads((sd / "run.json").read_text()).get("provenance", {})
        for src in prov.get("first", prov).get("seeded_from", []):
            if src.get("configs"):
                parts.append(f"{', '.join(src['configs'])} from `{Path(src['folder']).name}`")
    return (f" (this folder's own invocations; rows taken from earlier runs of the same jobs: "
            f"{'; '.join(dict.fromkeys(parts))})") if parts else ""


def _section(folder: Path) -> tuple[list[str], list[tuple[dict, dict]]]:
    if not (folder / "tables.json").is_file():  # Table 7: its table and the paper's beside
        doc = json.loads((folder / "table7.json").read_text())
        wall = (f"{doc['wall_s'] / 60:.0f} min wall on {doc.get('device', 'unknown')}"
                if "wall_s" in doc else "wall time not recorded")
        lines = [f"## {folder.name}", "", f"- Command: `{_command(folder)}`",
                 f"- Suite `{doc.get('suite', '?')}`; {wall}.", "",
                 (folder / "table7.md").read_text()]
        if (folder / "table7_paper.md").is_file():
            lines.append((folder / "table7_paper.md").read_text())
        return lines, []
    doc = json.loads((folder / "tables.json").read_text())
    lines = [f"## {folder.name}", "",
             f"- Command: `{_command(folder)}`",
             f"- Suite `{doc.get('suite')}`, simulator seeds {doc.get('seeds')}; "
             f"{doc.get('wall_s', 0) / 60:.0f} min wall on {doc.get('device', 'unknown')}"
             f"{_seeded(folder)}.", ""]
    pairs = []
    for t in doc["tables"]:
        lines += [table_markdown(t)]
        if t.get("paper_levels"):
            lines += [levels_markdown(t, t["paper_levels"])]
        if t.get("paper_comparison"):
            lines += [comparison_markdown(t, t["paper_comparison"])]
            pairs += [(t, c) for c in t["paper_comparison"]]
    return lines, pairs


def readme(root: Path = PAPER) -> str:
    folders = sorted(p for p in root.iterdir() if _is_table(p))
    body, pairs = [], []
    for f in folders:
        lines, ps = _section(f)
        body += lines
        pairs += ps
    agree = sum(c["signs_agree"] is True for _, c in pairs)
    differ = sum(c["signs_agree"] is False for _, c in pairs)
    zero = sum(c["signs_agree"] is False and c.get("no_effect_here", False) for _, c in pairs)
    excl = sum(c["ci_excludes_0"] for _, c in pairs)
    head = ["# The paper's tables at paper scale, offline", "",
            "Simulated VLM (`sim:strong`), procedural HM3D-scale houses; the paper used GPT-4o on "
            "HM3D. Δ in percentage points with 95% paired bootstrap CIs and Wilcoxon "
            "signed-rank p over matched units; several simulator seeds are pooled (a unit is a "
            "seed's episode). Regenerate a table with the command beside it, then "
            "`python experiments/paper_readme.py --publish runs/paper/NAME`.", "",
            "## Every Δ against the paper's", "",
            f"{len(pairs)} Δs: the signs agree in {agree}, disagree in {differ} ({zero} of them "
            f"where our two rows gave identical results, Δ 0), and the paper's +0.0 has no "
            f"sign in {len(pairs) - agree - differ}; our CI excludes 0 in {excl}.", "",
            "| Table | Row | Metric | Paper Δ | Our Δ [95% CI] | p | Signs agree | CI excludes 0 |",
            "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for t, c in pairs:
        ci = c["delta_ci"]
        ours = f"{c['delta']:+.1f}" + (f" [{ci[0]:+.1f}, {ci[1]:+.1f}]" if ci else "")
        p = "--" if c["p"] is None else f"{c['p']:.3g}"
        agree_s = {True: "yes", None: "--"}.get(c["signs_agree"], "**no**" + (
            " (Δ 0 here)" if c.get("no_effect_here") else ""))
        head.append(f"| {t['table']} ({t['task']}) | {c['label']} | {c['metric']} | "
                    f"{c['paper_delta']:+.1f} | {ours} | {p} | {agree_s} | "
                    f"{'yes' if c['ci_excludes_0'] else 'no'} |")
    return "\n".join(head + [""] + body) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--publish", action="append", default=[],
                    help="DIR[=NAME]: a finished acejax ablate folder to copy into "
                         "results/paper/ (as NAME, replacing it)")
    ap.add_argument("--root", type=Path, default=PAPER, help="results/paper by default")
    args = ap.parse_args()
    args.root.mkdir(parents=True, exist_ok=True)
    for spec in args.publish:
        run, _, name = spec.partition("=")
        print(f"published {run} -> {publish(Path(run), args.root, name or None)}")
    path = args.root / "README.md"
    notes = ""
    if path.is_file() and MARKER in path.read_text():
        notes = path.read_text().split(MARKER, 1)[1]
    path.write_text(readme(args.root) + "\n" + MARKER + notes)
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
