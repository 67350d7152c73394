"""The validation report: ``python -m validation.report --out DIR``.

Runs every validation case (:mod:`validation.cases`) on svquad (both plant variants) and
MuJoCo, the controller-port fidelity check and the attribution experiments, and writes
``DIR/report.md`` with the agreement table and PNG plots: svquad against MuJoCo for each
case, and the paper's experiments drawn in the style of its figures. ``--quick`` runs a
small subset (for the smoke test); ``--cases a,b`` picks cases by name.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402

from . import attribution, cases  # noqa: E402
from .cases import (
    BY_NAME,
    CASES,
    VARIANTS,
    agreement_of,
    mujoco_trace,
    params_for,
    svquad_trace,
    violations,
)  # noqa: E402
from .compare import errors  # noqa: E402
from .fidelity import replay  # noqa: E402
from .svquad import binary  # noqa: E402

QUICK = ("ol_thrust_above_hover", "ol_plates_ep1_05cm", "ep1_step_10cm", "ep1_step_01cm")
TABLE_CHANNELS = ("pos", "vel", "roll", "pitch", "yaw", "att", "ep1", "ep2", "com")
STYLE = {
    "mujoco": {"color": "black", "lw": 1.6, "label": "MuJoCo"},
    "multibody": {"color": "tab:blue", "lw": 1.1, "ls": "--", "label": "svquad multibody"},
    "paper": {"color": "tab:orange", "lw": 1.1, "ls": ":", "label": "svquad paper"},
}


def _fmt(x: float) -> str:
    return "0" if x == 0.0 else f"{x:.1e}"


def _every(tr, step: int = 10):
    return slice(None, None, step)


def _flat_guard(ax, series) -> None:
    """A channel that stays put (to rounding) is drawn as a flat line, not as magnified noise."""
    lo = min(float(np.min(y)) for y in series)
    hi = max(float(np.max(y)) for y in series)
    if hi - lo < 1e-9:
        mid = 0.5 * (lo + hi)
        ax.set_ylim(mid - 1e-3 - 1e-3 * abs(mid), mid + 1e-3 + 1e-3 * abs(mid))
        ax.ticklabel_format(useOffset=False, axis="y")


def plot_case(name: str, out: Path) -> str:
    """svquad (both variants) against MuJoCo for one case; returns the file name."""
    mj = mujoco_trace(name)
    rate = cases.rate_of(BY_NAME[name])
    svs = {v: svquad_trace(name, v) for v in VARIANTS}
    panels = [
        ("n_m", "north, m"),
        ("e_m", "east, m"),
        ("alt_m", "altitude, m"),
        ("roll_rad", "roll, rad"),
        ("pitch_rad", "pitch, rad"),
        ("yaw_rad", "yaw, rad"),
        ("ep1_m", "EP1, m"),
        ("ep2_m", "EP2, m"),
    ]
    fig, axes = plt.subplots(3, 3, figsize=(13, 8.5), sharex=True)
    for ax, (col, label) in zip(axes.flat, panels):
        s = _every(mj)
        y = -mj["d_m"] if col == "alt_m" else mj[col]
        ax.plot(mj.t[s], y[s], **STYLE["mujoco"])
        for v, sv in svs.items():
            ax.plot(sv.t[s], sv[col][s], **STYLE[v])
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
        _flat_guard(ax, [y] + [sv[col] for sv in svs.values()])
    ax = axes.flat[-1]
    for v, sv in svs.items():
        e = errors(sv, mj, rate)
        for ch, ls in (("pos", "-"), ("att", "--"), ("ep1", ":")):
            ax.semilogy(
                e["t"][::10],
                np.maximum(e[ch][::10], 1e-14),
                ls=ls,
                color=STYLE[v]["color"],
                lw=1,
                label=f"{v}: {ch}",
            )
    ax.set_ylabel("error vs MuJoCo (m, rad)")
    ax.set_ylim(1e-9, None)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=6, ncol=2)
    axes.flat[0].legend(fontsize=8)
    for ax in axes[-1]:
        ax.set_xlabel("t, s")
    fig.suptitle(f"{name}: {BY_NAME[name].title}")
    fig.tight_layout()
    fname = f"case_{name}.png"
    fig.savefig(out / fname, dpi=80)
    plt.close(fig)
    return fname


def _paper_figure(
    out: Path, fname: str, title: str, members: list[tuple[str, str]], panels: list[tuple[str, str]]
):
    """Each member (case, legend) drawn from MuJoCo (solid) and svquad paper (dashed)."""
    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.8))
    axes = np.atleast_1d(axes)
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(members)))
    for (name, legend), color in zip(members, colors):
        mj, sv = mujoco_trace(name), svquad_trace(name, "paper")
        for ax, (col, label) in zip(axes, panels):
            ym = -mj["d_m"] if col == "alt_m" else mj[col]
            ax.plot(mj.t[::10], ym[::10], color=color, lw=1.6, label=f"{legend} (MuJoCo)")
            ax.plot(
                sv.t[::10],
                sv[col][::10],
                color=color,
                lw=1.0,
                ls="--",
                label=f"{legend} (svquad paper)",
            )
            ax.set_xlabel("t, s")
            ax.set_ylabel(label)
            ax.grid(alpha=0.3)
    # Below the panels, where no curve runs under it.
    handles, labels = axes[0].get_legend_handles_labels()
    ncol = min(len(labels), 4)
    rows = -(-len(labels) // ncol)
    fig.legend(handles, labels, loc="lower center", ncol=ncol, fontsize=7, frameon=False)
    fig.suptitle(title)
    fig.tight_layout(rect=(0.0, 0.02 + 0.045 * rows, 1.0, 1.0))
    fig.savefig(out / fname, dpi=80)
    plt.close(fig)
    return fname


PAPER_FIGURES = (
    (
        "paper_ep1_steps.png",
        "Experiment 2: EP1 stepped at 1 s, attitude held at zero",
        [(f"ep1_step_{c:02d}cm", f"EP1 {c} cm") for c in (1, 5, 10, 15)],
        [("roll_rad", "roll, rad"), ("e_m", "east (lateral), m"), ("ep1_m", "EP1, m")],
    ),
    (
        "paper_ep2_steps.png",
        "Experiment 2: EP2 stepped at 1 s, attitude held at zero",
        [(f"ep2_step_{c:02d}cm", f"EP2 {c} cm") for c in (1, 5, 10, 15)],
        [("pitch_rad", "pitch, rad"), ("n_m", "north (longitudinal), m"), ("ep2_m", "EP2, m")],
    ),
    (
        "paper_both_plates.png",
        "Experiment 3: EP1 and EP2 both stepped to 10 cm at 1 s",
        [("both_plates_10cm", "both 10 cm")],
        [
            ("roll_rad", "roll, rad"),
            ("pitch_rad", "pitch, rad"),
            ("n_m", "north, m"),
            ("e_m", "east, m"),
        ],
    ),
    (
        "paper_roll_06_ep1.png",
        "Experiment 4: roll 0.6 rad at 1 s, EP1 ±14 cm at 4 s",
        [
            ("roll_06_ep1_plus14", "EP1 +14 cm (toward)"),
            ("roll_06_ep1_minus14", "EP1 -14 cm (away)"),
        ],
        [("roll_rad", "roll, rad"), ("e_m", "east, m"), ("ep1_m", "EP1, m")],
    ),
    (
        "paper_position_step.png",
        "Experiment 5: 300 m step east, paper's pure PID",
        [("position_step_no_assist", "no assist"), ("position_step_assist", "assist")],
        [("e_m", "east, m"), ("roll_rad", "roll, rad"), ("ep1_m", "EP1, m")],
    ),
    (
        "paper_open_loop_thrust.png",
        "Experiment 1: open loop, equal thrusts after 1 s of hover",
        [
            ("open_loop_above_hover", "5.0 N"),
            ("open_loop_below_hover", "4.3 N"),
            ("open_loop_oscillating", "0-15 N, 1 Hz"),
        ],
        [("alt_m", "altitude, m"), ("vd_mps", "down velocity, m/s")],
    ),
    (
        "paper_open_loop_sine.png",
        "Experiment 1: open loop, a sine on motors 1 and 2 after 1 s",
        [("open_loop_sine_motors_1_2", "sine on 1, 2")],
        [
            ("roll_rad", "roll, rad"),
            ("pitch_rad", "pitch, rad"),
            ("n_m", "north, m"),
            ("e_m", "east, m"),
        ],
    ),
)


def agreement_table(names: list[str], stat: str = "max") -> tuple[str, list[str]]:
    """The table of largest (``stat="max"``) or RMS errors, and the bound violations."""
    last = " | within bounds |" if stat == "max" else " |"
    head = "| case | loop | variant | " + " | ".join(TABLE_CHANNELS) + last
    rule = "|" + "---|" * (len(TABLE_CHANNELS) + (4 if stat == "max" else 3))
    rows, bad = [head, rule], []
    for name in names:
        case = BY_NAME[name]
        for v in VARIANTS:
            a = agreement_of(name, v)
            viol = violations(name, v, a)
            bad += viol
            cells = " | ".join(_fmt(getattr(a[c], stat)) for c in TABLE_CHANNELS)
            flag = (" | yes |" if not viol else " | **NO** |") if stat == "max" else " |"
            rows.append(f"| {name} | {case.kind} | {v} | {cells}{flag}")
    return "\n".join(rows), bad


def _why_lines(names: list[str]) -> list[str]:
    groups: dict[str, list[str]] = {}
    for n in names:
        groups.setdefault(BY_NAME[n].why, []).append(n)
    return [f"- {why}: " + ", ".join(f"`{n}`" for n in ns) for why, ns in groups.items()]


def fidelity_table(names: list[str]) -> str:
    rows = [
        "| scenario | variant | steps | thrust, N | attitude setpoints, rad | plate setpoints, m | plate forces, N |",
        "|---|---|---|---|---|---|---|",
    ]
    for name in names:
        case = BY_NAME[name]
        for v in VARIANTS:
            f = replay(case.scenario, params_for(case, v), svquad_trace(name, v))
            rows.append(
                f"| {name} | {v} | {f.rows - 1} | {_fmt(f.thrust_n)} | {_fmt(f.attitude_sp_rad)} | "
                f"{_fmt(f.plate_sp_m)} | {_fmt(f.plate_force_n)} |"
            )
    return "\n".join(rows)


def attribution_table(rows) -> str:
    out = [
        "| simplification | case | channel | largest error: paper vs MuJoCo, then with it taken out | how |",
        "|---|---|---|---|---|",
    ]
    for r in rows:
        steps = " → ".join(f"{_fmt(v)} ({label})" for label, v in r.steps)
        out.append(f"| {r.experiment} | {r.case} | {r.channel} | {steps} | {r.note} |")
    return "\n".join(out)


def build(out: Path, names: list[str], with_attribution: bool = True) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.monotonic()
    table, bad = agreement_table(names)
    rms_table, _ = agreement_table(names, "rms")
    closed = [n for n in names if BY_NAME[n].kind == "closed"]
    fidelity = fidelity_table(closed) if closed else "(no closed-loop case selected)"
    attr = attribution_table(attribution.all_rows()) if with_attribution else "(skipped)"
    case_plots = [plot_case(n, out) for n in names]
    figs = []
    for fname, title, members, panels in PAPER_FIGURES:
        if all(m in names for m, _ in members):
            figs.append((title, _paper_figure(out, fname, title, members, panels)))
    elapsed = time.monotonic() - t0

    lines = [
        "# svquad validation against MuJoCo",
        "",
        (
            f"Generated by `python -m validation.report --out {out}` with MuJoCo {mujoco.__version__}, "
            f"Python {platform.python_version()}, svquad binary `{os.path.relpath(binary(), cases.REPO)}`, "
            f"parameters `params/default.params` (+ each scenario's `[params]`); {len(names)} cases in {elapsed:.0f} s."
        ),
        "",
        (
            'Each case is flown by svquad (`model = "paper"` and `"multibody"`, trace at the step rate) '
            "and by MuJoCo's model of the same vehicle under a port of svquad's controller and scenario "
            "runner, with identical inputs. Figures are the largest / RMS error over the run: `pos` and `vel` "
            "as distances (m, m/s), Euler angles wrapped (rad), `att` the angle between the two attitudes "
            "(rad), plates (m), `com` the body-frame COM (svquad's formula against MuJoCo's own). svquad's "
            "trace is read with twelve decimals, so 5e-13 is the floor of every figure."
        ),
        "",
        "## Agreement",
        "",
        "### Largest error over the run",
        "",
        table,
        "",
        "All within their bounds."
        if not bad
        else "**Out of bounds:**\n\n" + "\n".join(f"- {b}" for b in bad),
        "",
        (
            "Bounds: multibody 5e-10 in every channel (cases where a plate strikes its stop: pos 1e-3 m, "
            "vel 3e-2 m/s, angles 2e-3 rad, plates 3e-4 m, MuJoCo's stop being a stiff joint limit; EP1 "
            "held pressed on its stop: pos 7e-7 m, vel 2e-7 m/s, angles 4e-8 rad, plates 7e-8 m); "
            "paper 5e-10 where the plates are retracted and still, elsewhere twice the figures measured when "
            "the suite was written. What limits the paper variant:"
        ),
        "",
        *_why_lines(names),
        "",
        "### RMS error over the run",
        "",
        rms_table,
        "",
        "## Where the paper model's errors come from",
        "",
        attr,
        "",
        "## Controller port fidelity",
        "",
        (
            "svquad's own traces replayed through the Python controller: largest difference "
            "between what the port commands from svquad's state and what svquad commanded (the port "
            "reads svquad's state, plate velocities included, to the trace's twelve decimals)."
        ),
        "",
        fidelity,
        "",
        "## The paper's experiments",
        "",
        (
            "MuJoCo (solid) and svquad's paper model (dashed); svquad's multibody model is indistinguishable "
            "from MuJoCo at this scale."
        ),
        "",
        *[f"### {title}\n\n![{title}]({fname})\n" for title, fname in figs],
        "## svquad against MuJoCo, case by case",
        "",
        *[f"### {n}\n\n{BY_NAME[n].title}.\n\n![{n}]({p})\n" for n, p in zip(names, case_plots)],
    ]
    report = out / "report.md"
    report.write_text("\n".join(lines) + "\n")
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m validation.report", description=__doc__.split("\n\n")[0]
    )
    ap.add_argument("--out", required=True, type=Path, help="output folder (created if missing)")
    ap.add_argument("--quick", action="store_true", help="a small subset of the cases (smoke test)")
    ap.add_argument("--cases", help="comma-separated case names (default: all)")
    args = ap.parse_args(argv)
    if args.cases:
        names = [n.strip() for n in args.cases.split(",") if n.strip()]
        unknown = [n for n in names if n not in BY_NAME]
        if unknown:
            ap.error(f"unknown cases {unknown}; known: {', '.join(BY_NAME)}")
    elif args.quick:
        names = list(QUICK)
    else:
        names = [c.name for c in CASES]
    report = build(args.out, names, with_attribution=not args.quick)
    print(f"wrote {report}")
    _, bad = agreement_table(names)
    if bad:
        print("\n".join(bad), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
