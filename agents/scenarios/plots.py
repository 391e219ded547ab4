"""The paper's Figures 13 and 15, redrawn from a simulated run (matplotlib, Agg)."""

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display on a vehicle computer or in CI
import matplotlib.pyplot as plt  # noqa: E402

from agents.scenarios.paper_field import Trace  # noqa: E402

COLOURS = {"paper": "tab:red", "default": "tab:blue", "default-eq3-turns": "tab:green"}


def figure_13(traces: dict[str, Trace], path: Path) -> None:
    """Both vehicles' paths in UTM metres, one panel per controller."""
    fig, axes = plt.subplots(1, len(traces), figsize=(6 * len(traces), 6), squeeze=False)
    for ax, (name, trace) in zip(axes[0], traces.items(), strict=True):
        ax.plot(
            [p[0] for p in trace.tractor],
            [p[1] for p in trace.tractor],
            "k-",
            lw=1.2,
            label="tractor",
        )
        ax.plot(
            [p[0] for p in trace.robot],
            [p[1] for p in trace.robot],
            "-",
            lw=1.2,
            color=COLOURS.get(name, "tab:green"),
            label="robot tractor",
        )
        ax.plot(
            [p[0] for p in trace.slot],
            [p[1] for p in trace.slot],
            ":",
            lw=0.8,
            color="grey",
            label="its slot (T_ref)",
        )
        ax.set_title(f"Figure 13, simulated: {name} controller")
        ax.set_xlabel("UTM easting (m)")
        ax.set_ylabel("UTM northing (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.ticklabel_format(useOffset=False, style="plain")
        ax.grid(True, lw=0.3)
        ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def figure_15(traces: dict[str, Trace], path: Path) -> None:
    """(a) distance, (b) orientation between tractor and robot; (c), (d) their speeds."""
    fig, axes = plt.subplots(5, 1, figsize=(10, 12), sharex=True)
    first = next(iter(traces.values()))
    for name, trace in traces.items():
        colour = COLOURS.get(name, "tab:green")
        distance = [
            math.hypot(t[0] - r[0], t[1] - r[1])
            for t, r in zip(trace.tractor, trace.robot, strict=True)
        ]
        axes[0].plot(trace.t, distance, color=colour, lw=1, label=name)
        axes[1].plot(
            trace.t,
            [math.degrees(e) for e in trace.heading_error_rad],
            color=colour,
            lw=1,
            label=name,
        )
        axes[3].plot(trace.t, trace.robot_speed_mps, color=colour, lw=1, label=name)
        axes[4].plot(trace.t, trace.slot_error_m, color=colour, lw=1, label=name)
    axes[2].plot(first.t, first.tractor_speed_mps, "k-", lw=1, label="tractor")
    titles = [
        ("(a) distance between the tractor and the robot", "m"),
        ("(b) orientation between the tractor and the robot", "deg"),
        ("(c) tractor speed", "m/s"),
        ("(d) robot speed", "m/s"),
        ("slot error |robot − T_ref| (not in the paper)", "m"),
    ]
    turns = _turn_spans(first)
    for ax, (title, unit) in zip(axes, titles, strict=True):
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, lw=0.3)
        ax.legend(loc="upper right", fontsize=8)
        for start, end in turns:
            ax.axvspan(start, end, color="0.9", zorder=0)
    axes[0].axhline(7.0, color="grey", lw=0.6, ls="--")
    axes[4].set_yscale("symlog", linthresh=0.1)
    axes[-1].set_xlabel("time (s); headland turns shaded")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def _turn_spans(trace: Trace) -> list[tuple[float, float]]:
    spans, start = [], None
    for t, phase in zip(trace.t, trace.phase, strict=True):
        if phase == "turn" and start is None:
            start = t
        elif phase != "turn" and start is not None:
            spans.append((start, t))
            start = None
    return spans


def write_figures(traces: dict[str, Trace], directory: Path) -> list[Path]:
    directory.mkdir(parents=True, exist_ok=True)
    paths = [directory / "figure13_paths.png", directory / "figure15_distance_speed.png"]
    figure_13(traces, paths[0])
    figure_15(traces, paths[1])
    return paths
