"""Print the README evidence table (Markdown) from sweep reports.

    python scripts/evidence_table.py runs/sweeps/evidence/report.json controller,noise \\
        runs/sweeps/evidence_saturation/report.json robot.saturation ...

Arguments come in pairs: a sweep's ``report.json`` and the comma-separated group (as
declared in the sweep file's ``groups``) whose rows to print.
"""

import json
import sys

HEADER = (
    "| geometry | group | runs | contained | 95 % CI (Wilson) | worst margin [m] | 5th pct margin [m] "
    "| median conv. [s] | never conv. | saturated share |\n"
    "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |"
)


def rows(report_path: str, by: list[str]) -> list[str]:
    with open(report_path, encoding="utf-8") as fh:
        report = json.load(fh)
    geometry = report["base_scenario"].rsplit("/", 1)[-1].removesuffix(".yaml")
    for group in report["groups"]:
        if group["by"] == by:
            break
    else:
        sys.exit(f"{report_path} has no group {by}; it has {[g['by'] for g in report['groups']]}")
    lines = []
    for row in group["rows"]:
        label = ", ".join(str(v) for v in row["group"].values())
        lo, hi = row["containment_ci95"]
        conv = row["convergence_median_s"]
        rate = f"{row['n_contained']} ({100 * row['containment_rate']:.1f} %)"
        margins = f"{row['min_margin_m']:+.4f} | {row['min_margin_p05_m']:+.4f}"
        lines.append(
            f"| {geometry} | {label} | {row['n_runs']} | {rate} | [{100 * lo:.1f}, {100 * hi:.1f}] % "
            f"| {margins} | {'-' if conv is None else f'{conv:.1f}'} | {row['n_never_converged']} "
            f"| {100 * row['saturated_share']:.1f} % |"
        )
    return lines


def main() -> None:
    args = sys.argv[1:]
    if not args or len(args) % 2:
        sys.exit(__doc__)
    print(HEADER)
    for path, by in zip(args[::2], args[1::2], strict=True):
        print("\n".join(rows(path, by.split(","))))


if __name__ == "__main__":
    main()
