"""`pleura report RESULTS_DIR`: tables, statistics and figures from a study's saved results.

Reads `study.json`, `trials.json` and `results.csv`; writes `stats.json`, `report.md` and
`figures/`, and fills the force peaks of rows without them from the trials' MCAPs
(recorded_forces.py). The probe-path and reference-vs-constrained figures are drawn from the first
pair's MCAPs (recorder/recording_figures.py), so nothing is simulated again; a figure that
cannot be drawn is named in the output, not left out silently.
"""

from __future__ import annotations

import json
from pathlib import Path

from services.recorder.recording_figures import draw_fixtures_figure, draw_probe_path_figure
from services.study.figures import plot_durations, plot_mechanisms
from services.study.recorded_forces import fill_recorded_forces
from services.study.report_text import report_markdown
from services.study.results_table import from_csv, to_csv
from services.study.study_statistics import study_statistics


def regenerate(results: Path, trial_figures: bool = True) -> dict:
    results = Path(results)
    study = json.loads((results / "study.json").read_text())
    trials = json.loads((results / "trials.json").read_text())
    rows = from_csv((results / "results.csv").read_text())
    run_dirs = {t["trial"]["trial_id"]: t["run_dir"] for t in trials if t.get("run_dir")}
    if fill_recorded_forces(rows, results, run_dirs):
        (results / "results.csv").write_text(to_csv(rows))
    stats = study_statistics(rows)
    (results / "stats.json").write_text(json.dumps(stats, indent=2))
    figures = results / "figures"
    figures.mkdir(exist_ok=True)
    drawn = []
    for profile in sorted({r["profile"] for r in rows}):
        drawn.append(plot_durations(rows, figures / f"durations_{profile}.png", profile))
        drawn.append(plot_mechanisms(rows, figures / f"mechanisms_{profile}.png", profile))
    if trial_figures:
        drawn += _trial_figures(results, trials, figures)
    text = report_markdown(
        study["design"], stats, rows, study.get("timing", {}), study.get("reach_miss_mm")
    )
    text += "\n## Figures\n\n" + "\n".join(
        f"- `{p.relative_to(results)}`" for p in drawn if p.exists()
    )
    (results / "report.md").write_text(text + "\n")
    return stats


def _trial_figures(results: Path, trials: list[dict], figures: Path) -> list[Path]:
    """Probe path over the ribs and reference vs constrained, for each condition of the
    first pair that has recordings."""
    done = [t for t in trials if t.get("status") == "ok"]
    if not done:
        return []
    first = done[0]["trial"]["pair_id"]
    out = []
    for t in (t for t in done if t["trial"]["pair_id"] == first):
        mcap = results / t["run_dir"] / "trial.mcap"
        if not mcap.exists():
            continue
        name = t["trial"]["trial_id"]
        path_png, fixtures_png = figures / f"path_{name}.png", figures / f"fixtures_{name}.png"
        subject = Path(t["subject"]) if t.get("subject") else None
        out += _drawn(path_png, draw_probe_path_figure, mcap, path_png, subject)
        out += _drawn(fixtures_png, draw_fixtures_figure, mcap, fixtures_png)
    return out


def _drawn(figure: Path, draw, *args) -> list[Path]:
    """[figure] once drawn; [] (and the reason printed) when it cannot be."""
    try:
        draw(*args)
    except (OSError, ValueError) as exc:
        print(f"  report: {figure.name} not drawn: {exc}", flush=True)
        return []
    return [figure]
