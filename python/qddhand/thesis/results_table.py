"""README's table of reproduced thesis results, written from the JSON of
``qddhand reproduce --all --json`` and nothing else: every measured figure in it comes from a
result's metrics. ``tests/python/thesis/test_reproduce_all.py`` runs the full results and fails when
README's table is not the one this module writes from them.

    qddhand reproduce --all --json > all.json
    python -m qddhand.results_table all.json --write     # rewrites README.md's table
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any, Callable, Dict, List, Sequence

__all__ = ["render", "rewrite", "BEGIN", "END"]

BEGIN = "<!-- results table: python -m qddhand.results_table (from qddhand reproduce --all --json) -->"
END = "<!-- end of results table -->"

M = Dict[str, Any]


def _r1(m: M) -> str:
    return f"slope = kt within {100 * m['slope_error_max']:.2f} % ({m['levels']} levels, both motors)"


def _r2(m: M) -> str:
    return (f"i_d RMS {m['id_rms_with_pi']:.3f} A with the PI, {m['id_rms_without_pi']:.3f} A with "
            f"U_d = 0 ({m['ratio']:.1f}x)")


def _r3(m: M) -> str:
    k0 = m["stiffness_commanded"]
    others = [(k, s) for k, s in zip(m["stiffnesses"], m["slopes"]) if k != k0]
    ks = " / ".join(f"{k:g}" for k, _ in others)
    errs = " / ".join(f"{100 * (s / k - 1):+.1f}" for k, s in others)
    cal = " / ".join(f"{100 * (s / k - 1):+.1f}" for k, s in zip(m["stiffnesses"], m["calibrated_slopes"])
                     if k != k0)
    return (f"slope {m['slope']:.1f} N/m ({100 * m['slope_error']:.1f} % off), up to "
            f"{m['force_max_n']:.1f} N; at {ks} N/m: {errs} % as built, {cal} % calibrated "
            f"(cogging fed forward)")


def _r4(m: M) -> str:
    ks, mean = m["stiffness"], m["mean_error_m"]
    low = " / ".join(f"{1e3 * e:.2g}" for e in mean[:-1])
    return (f"mean error {low} mm at k = {' / '.join(f'{k:g}' for k in ks[:-1])} N/m (max "
            f"{1e3 * m['base_max_error_m']:.1f} mm); k = {ks[-1]:g} oscillates "
            f"({1e3 * m['oscillation_m'][-1]:.1f} mm), cured by b = {m['cure_damping']:g} "
            f"({1e3 * m['cured_oscillation_m']:.2f} mm); motors only "
            f"{1e3 * m['motors_only_mean_error_m']:.1f} mm vs {1e3 * mean[0]:.1f} mm")


def _r5(m: M) -> str:
    return f"mean {1e3 * m['mean_error_m']:.2f} mm, max {1e3 * m['max_error_m']:.1f} mm"


def _r6(m: M) -> str:
    return (f"theta2 ends at {m['theta2_final_without']:.2f} rad without it, "
            f"{m['theta2_final_with']:+.2f} rad with it")


def _r7(m: M) -> str:
    names = list(m)
    held = "held" if all(m[n]["held"] for n in names) else "NOT all held"
    slip = " / ".join(f"{m[n]['shift_mm']:.2f}" for n in names)
    f = [m[n]["peak_force_n"] for n in names]
    return (f"{', '.join(names[:-1])}, {names[-1]} {held} through a 30 mm lift (slip {slip} mm, "
            f"{min(f):.1f}-{max(f):.1f} N per tip)")


def _r8(m: M) -> str:
    names = list(m)
    peaks = " / ".join(f"{m[n]['peak_force_n']:.2f}" for n in names)
    limits = " / ".join(f"{m[n]['limit_n']:g}" for n in names)
    tol = [m[n]["tolerance_n"] for n in names]
    unl = [m[n]["unlimited_peak_force_n"] for n in names]
    none = "none broken" if not any(m[n]["broken"] for n in names) else "SOME BROKEN"
    all_break = "all break" if all(m[n]["unlimited_broken"] for n in names) else "not all break"
    return (f"card / chip / egg (hen's) peak {peaks} N at limits {limits} N (tolerance "
            f"{min(tol):.2f}-{max(tol):.2f} N: motor friction and cogging + finger weight at the "
            f"tip), {none}; without the limit {all_break} ({min(unl):.0f}-{max(unl):.0f} N)")


def _r9(m: M) -> str:
    pull = max(max(abs(c) for c in p) for p in m["pulls_n"])
    return (f"60 mm ball, mu = {m['friction']:g}: moves {m['max_move_mm']:.2f} mm under a "
            f"{pull:.1f} N pull that friction alone ({m['friction_could_hold_n']:.2f} N) could not "
            f"hold, returns within {m['returned_within_mm']:.2f} mm")


def _r10(m: M) -> str:
    force = max(max(abs(c) for c in w[0]) for w in m["wrenches"])
    torque = max(abs(w[1]) for w in m["wrenches"])
    kept = "both contacts kept" if m["kept_throughout"] else "contact LOST"
    a, b = m["final_shift_mm"]
    return (f"{kept} through +-{force:g} N and {torque:g} N m (pliers shift {a:.1f} / {b:.1f} mm, "
            f"turn {abs(m['final_turn_rad']):.2f} rad)")


def _r11(m: M) -> str:
    balls = [k for k in m if k.startswith("ball_table_")]
    eggs = [k for k in m if k.startswith("egg_table_")]
    heights = " / ".join(k[len("ball_table_"):-2] for k in balls)
    trig = sorted({round(1e3 * m[k]["time_to_trigger_s"]) for k in balls})
    trig_s = f"{trig[0]}" if len(trig) == 1 else f"{trig[0]}-{trig[-1]}"
    before = all(m[k]["fired_before_bottom"] for k in balls)
    held = all(m[k]["held"] for k in balls)
    egg_f = [m[k]["peak_force_n"] for k in eggs]
    egg = m[eggs[0]]
    unbroken = all(m[k]["held"] and not m[k]["broken"] for k in eggs)
    return (f"ball {'held' if held else 'NOT held'} at table heights {heights} mm unknown to the "
            f"controller, trigger {trig_s} ms after contact, "
            f"{'before' if before else 'NOT before'} the bottom of the stroke; hen's egg "
            f"(44 x 57 mm) at {egg['speed_m_s']:g} m/s with a {egg['force_limit_n']:g} N limit "
            f"{'held unbroken' if unbroken else 'NOT held unbroken'}, closing impact "
            f"{min(egg_f):.2f}-{max(egg_f):.2f} N (breaks at {egg['break_force_n']:g} N)")


def _r12(m: M) -> str:
    rot = m["rotate_+0.4rad"]
    tr = m["translate_+6mm"]
    return (f"turns +-{abs(rot['rotation_rad']):.2f} rad against the no-slip "
            f"{abs(rot['no_slip_rad']):.2f} rad (slip {100 * rot['slip']:+.0f} %; the tip centres "
            f"roll it {abs(rot['rolling_estimate_rad']):.2f} rad, the tips' own turn with the "
            f"distal links the rest); translates {tr['translation_mm']:.1f} mm against the "
            f"no-slip {tr['no_slip_mm']:.1f} mm (slip {100 * tr['slip']:+.0f} %; set points "
            f"{tr['commanded_mm']:g} mm)")


def _r13(m: M) -> str:
    s, c = m["screwdriver"], m["bottle_cap"]
    return (f"screwdriver {s['turn_rad']:.2f} rad, bottle cap {c['turn_rad']:.2f} rad in "
            f"{s['cycles']} cycles against the no-slip {s['no_slip_rad']:.2f} / "
            f"{c['no_slip_rad']:.2f} rad (slip {100 * s['slip']:+.1f} / {100 * c['slip']:+.1f} %; "
            f"the set points' stroke alone: {s['rolling_estimate_rad']:.1f} rad)")


def _r14(m: M) -> str:
    p, c = m["pencil"], m["card"]
    same = "same slide" if abs(p["push2"]["slide_mm"] - p["push1"]["slide_mm"]) < 0.5 else "another slide"
    bent = "at full kx it bends" if c["full_x_stiffness"].get("broken") else "nor at full kx"
    return (f"pencil slides {p['push1']['slide_mm']:.1f} mm and a playing card "
            f"{c['push1']['slide_mm']:.1f} mm relative to the fingertips, both reset by gravity and "
            f"pushed again ({same}); card's palm force peaks at "
            f"{c['push1']['palm_force_peak_n']:.2f} N, {c['push1']['palm_over_buckling_load']:.2f} of "
            f"its Euler load ({'not bent' if not c['push1']['broken'] else 'BENT'}; {bent})")


def _r15(m: M) -> str:
    w = m["wait_15mm_below"]
    where = "between the fingertips" if w["between_tips"] else "NOT between the fingertips"
    off = "off the table" if w["table_force_n"] == 0.0 else "on the table"
    return (f"coin ends pinched {where} ({w['left_force_n']:.2f} / {w['right_force_n']:.2f} N, "
            f"difference = its weight), {off}; both fingers on the theta2 > 0 branch")


def _r16(m: M) -> str:
    return (f"{1e4 * m['shared_area_m2']:.1f} cm^2 shared ({100 * m['shared_fraction']:.0f} % of "
            f"one finger's)")


#: id -> (experiment, measured-figure writer, criterion), README's columns.
ROWS: Dict[str, tuple] = {
    "R1": ("torque vs current", _r1, "within 2 %"),
    "R2": ("i_d PI on vs off", _r2, "clearly lower"),
    "R3": ("fingertip on a scale, ky = 100 N/m and 50-2000 N/m", _r3,
           "within 3 %: at 100 N/m as built, to 8.2 N; at every ky calibrated"),
    "R4": ("circle 2 cm radius (one path segment)", _r4, "< 1 cm, falling with k, cured, closer"),
    "R5": ("rectangle (four line segments, looping)", _r5, "small"),
    "R6": ("tau* special case", _r6, "stuck / recovers"),
    "R7": ("force-closure grasps", _r7, "held"),
    "R8": ("fragile objects, force limit", _r8,
           "peak within limit + friction, cogging and weight, nothing breaks"),
    "R9": ("form closure (joint space)", _r9, "holds"),
    "R10": ("wrench on pliers", _r10, "grasp kept"),
    "R11": ("smack-and-snatch", _r11, "closes without pausing"),
    "R12": ("in-hand ball", _r12, "rolls and moves, slip within 10 % each"),
    "R13": ("cylinder on a fixed axis", _r13, "turns, the way the strokes roll it, slip within 10 %"),
    "R14": ("push against the palm, kx halved", _r14, "slides; pencil and card"),
    "R15": ("coin off a table edge", _r15, "between the tips"),
    "R16": ("workspaces", _r16, "overlap"),
}


def render(results: Sequence[Dict[str, Any]]) -> str:
    """The table (header, one row per result in ``results``' order) from the JSON list that
    ``qddhand reproduce --all --json`` prints. A result that failed says so in its row."""
    lines = ["| # | experiment | measured | criterion |", "|---|---|---|---|"]
    for r in results:
        rid = r["id"]
        if rid not in ROWS:
            raise ValueError(f"results: no README row for {rid!r}")
        what, fmt, criterion = ROWS[rid]
        measured = fmt(r["metrics"]) + ("" if r["passed"] else " **(fails its criterion)**")
        lines.append(f"| {rid} | {what} | {measured} | {criterion} |")
    return "\n".join(lines)


def rewrite(readme_text: str, table: str) -> str:
    """README text with the table between BEGIN and END replaced; ValueError without markers."""
    if BEGIN not in readme_text or END not in readme_text:
        raise ValueError("README: the results table markers are missing")
    head, rest = readme_text.split(BEGIN, 1)
    _old, tail = rest.split(END, 1)
    return f"{head}{BEGIN}\n{table}\n{END}{tail}"


def table_in(readme_text: str) -> str:
    """The table README holds between the markers."""
    return readme_text.split(BEGIN, 1)[1].split(END, 1)[0].strip("\n")


def main(argv: List[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m qddhand.results_table", description=__doc__.split("\n\n")[0])
    p.add_argument("json", help="the output of qddhand reproduce --all --json ('-': stdin)")
    p.add_argument("--write", action="store_true", help="rewrite README.md's table")
    p.add_argument("--readme", default=str(Path(__file__).resolve().parents[3] / "README.md"))
    a = p.parse_args(argv)
    data = json.load(sys.stdin if a.json == "-" else open(a.json))
    table = render(data)
    if a.write:
        path = Path(a.readme)
        path.write_text(rewrite(path.read_text(), table))
    else:
        print(table)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
