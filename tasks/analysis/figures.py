"""The paper's Figures 13 and 15, drawn from a recorded session (PNG, matplotlib)."""

import io

import matplotlib
import numpy as np

from tasks.analysis.load import Session
from tasks.analysis.metrics import join_index
from tasks.models import Task

matplotlib.use("Agg")  # a server has no display
import matplotlib.pyplot as plt  # noqa: E402


def figure_13_png(session: Session) -> bytes:
    """Both paths in UTM metres, the slot dotted."""
    fig, ax = plt.subplots(
        figsize=_map_size(np.vstack([session.tractor[:, :2], session.robot[:, :2]]))
    )
    ax.plot(session.tractor[:, 0], session.tractor[:, 1], "k-", lw=1.2, label="tractor")
    ax.plot(
        session.robot[:, 0],
        session.robot[:, 1],
        "-",
        lw=1.2,
        color="tab:blue",
        label="robot tractor",
    )
    ax.plot(
        session.slot[:, 0], session.slot[:, 1], ":", lw=0.8, color="grey", label="its slot (T_ref)"
    )
    joined = join_index(session, *session.along_cross_m)
    if joined:
        x, y = session.robot[joined, :2]
        ax.plot([x], [y], "o", color="tab:orange", label="joined: held its place from here")
    ax.set_title(f"Figure 13: {_session_title(session.task)}", fontsize=10)
    ax.set_xlabel("UTM easting (m)")
    ax.set_ylabel("UTM northing (m)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.ticklabel_format(useOffset=False, style="plain")
    ax.grid(True, lw=0.3)
    ax.legend(loc="best", fontsize=8)
    return _png(fig)


def _map_size(xy: np.ndarray, width_in: float = 10.0) -> tuple[float, float]:
    """A figure shaped like the drive, so equal axes do not leave half of it blank."""
    dx, dy = np.ptp(xy, axis=0)
    return width_in, float(np.clip(width_in * dy / max(dx, 1.0), 4.0, 10.0)) + 1.0


def figure_15_png(session: Session) -> bytes:
    """(a) distance, (b) orientation between tractor and robot; (c), (d) their speeds."""
    fig, axes = plt.subplots(5, 1, figsize=(10, 12), sharex=True)
    t = session.t_s
    series = [
        ("(a) distance between the tractor and the robot", "m", session.distance_m),
        (
            "(b) orientation between the tractor and the robot",
            "deg",
            np.degrees(session.heading_error_rad),
        ),
        ("(c) tractor speed", "m/s", session.tractor_speed_mps),
        ("(d) robot speed", "m/s", session.robot_speed_mps),
        ("slot error |robot − T_ref| (not in the paper)", "m", session.slot_error_m),
    ]
    spans = _turn_spans(t, session.in_turn)
    joined = join_index(session, *session.along_cross_m)
    for ax, (title, unit, values) in zip(axes, series, strict=True):
        ax.plot(t, values, color="k" if "tractor speed" in title else "tab:blue", lw=1)
        ax.set_title(title, fontsize=10)
        ax.set_ylabel(unit)
        ax.grid(True, lw=0.3)
        for start, end in spans:
            ax.axvspan(start, end, color="0.9", zorder=0)
        if joined:
            ax.axvspan(t[0], t[joined], color="tab:orange", alpha=0.12, zorder=0)
    axes[0].axhline(
        float((session.task.params or {}).get("lambda_m") or 7.0), color="grey", lw=0.6, ls="--"
    )
    axes[4].set_yscale("symlog", linthresh=0.1)
    axes[-1].set_xlabel(
        "time since the start of the session (s); headland turns shaded grey, "
        + (
            "it never held its place"
            if joined is None
            else "the join (until it held its place) orange"
        )
    )
    fig.suptitle(f"Figure 15: {_session_title(session.task)}", fontsize=11)
    return _png(fig)


def _session_title(task: Task) -> str:
    params = task.params or {}
    return (
        f"{task.vehicle} following {task.leader}, task {task.id} "
        f"({params.get('controller') or 'default'}, {params.get('mode')}, "
        f"λ = {params.get('lambda_m')} m)"
    )


def _turn_spans(t_s: np.ndarray, in_turn: np.ndarray) -> list[tuple[float, float]]:
    spans, start = [], None
    for t, turning in zip(t_s, in_turn, strict=True):
        if turning and start is None:
            start = t
        elif not turning and start is not None:
            spans.append((start, t))
            start = None
    if start is not None:
        spans.append((start, t_s[-1]))
    return spans


def _png(fig) -> bytes:
    buffer = io.BytesIO()
    fig.tight_layout()
    fig.savefig(buffer, format="png", dpi=100)
    plt.close(fig)
    return buffer.getvalue()
