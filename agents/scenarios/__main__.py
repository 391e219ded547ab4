"""python -m agents.scenarios paper-field [--link ideal|realistic] [--seeds N] [--json]
[--plots DIR] | reconfigure [--json]"""

import argparse
import json
import sys
from pathlib import Path

from agents.control.kinematics import Limits
from agents.demo_farm import ROBOT_MAX_SPEED_MPS
from agents.scenarios import paper_field, realistic, reconfigure

METRICS = (
    "rms_slot_error_straight_m",
    "max_slot_error_straight_m",
    "max_slot_error_turn_m",
    "reconverge_s",
    "mean_leader_distance_m",
    "rms_heading_error_deg",
    "saturated_fraction",
    "min_separation_m",
    "sim_s",
    "wall_s",
)


def parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser(prog="python -m agents.scenarios")
    sub = parser.add_subparsers(dest="scenario", required=True)
    field = sub.add_parser("paper-field", help="the paper's field test, every controller")
    field.add_argument("--json", action="store_true", help="print the figures as JSON")
    field.add_argument("--plots", type=Path, metavar="DIR", help="write Figures 13 and 15 here")
    field.add_argument(
        "--link",
        choices=("ideal", "realistic"),
        default="ideal",
        help="ideal: a perfect link and world; realistic: latency, loss, outages, slip, "
        "drift, a wandering driver (several seeds, the worst of each figure)",
    )
    field.add_argument(
        "--robot-max-speed",
        type=float,
        default=None,
        metavar="MPS",
        help=f"default 2.0 (ideal) or {ROBOT_MAX_SPEED_MPS} (realistic: the demo robot's)",
    )
    field.add_argument("--seed", type=int, default=7, help="the noise seed (ideal)")
    field.add_argument("--seeds", type=int, default=20, help="seeds 1..N (realistic)")
    field.add_argument(
        "--ablation",
        action="store_true",
        help="also run the default law with equation (3)'s slot through the turns",
    )
    again = sub.add_parser("reconfigure", help="two followers, one leaves to charge")
    again.add_argument("--json", action="store_true")
    again.add_argument("--robot-max-speed", type=float, default=2.0, metavar="MPS")
    return parser.parse_args(argv)


def table(results: dict[str, dict[str, object]]) -> str:
    names = list(results)
    width = max(12, *(len(n) + 2 for n in names))
    lines = [f"{'metric':<28}" + "".join(f"{n:>{width}}" for n in names)]
    for metric in METRICS:
        cells = "".join(f"{_cell(results[n].get(metric)):>{width}}" for n in names)
        lines.append(f"{metric:<28}{cells}")
    return "\n".join(lines)


def _cell(value: object) -> str:
    return "never" if value is None else str(value)


def run_realistic(args: argparse.Namespace) -> None:
    speed = args.robot_max_speed or ROBOT_MAX_SPEED_MPS
    settings = realistic.RealisticSettings(robot_max_speed_mps=speed, seeds=args.seeds)
    results = realistic.run(settings, progress=None if args.json else sys.stderr)
    if args.json:
        print(json.dumps(results, indent=2))
        return
    print(
        f"paper-field, realistic link: {args.seeds} seeds; 0.1 s ± 0.03 s latency, 20 % loss, "
        "a 3 s outage in a row and one in a turn, clocks off by up to 0.5 s; "
        "5 % wheel slip, 10 % yaw slip, 0.01 rad/s yaw bias; RTK drift 2 cm (τ 30 s); "
        f"the driver wanders ±0.15 m; robot limit {speed} m/s. The worst seed of each figure:"
    )
    worst = {name: results[name]["worst"] for name in results}
    width = 12
    print(f"{'metric':<34}" + "".join(f"{n:>{width}}" for n in worst))
    for metric in realistic.METRICS:
        cells = "".join(f"{_cell(worst[n].get(metric)):>{width}}" for n in worst)
        print(f"{metric:<34}{cells}")


def run_paper_field(args: argparse.Namespace) -> None:
    if args.link == "realistic":
        run_realistic(args)
        return
    speed = 2.0 if args.robot_max_speed is None else args.robot_max_speed
    settings = paper_field.Settings(robot_max_speed_mps=speed, seed=args.seed)
    results = paper_field.run(settings, ablation=args.ablation)
    figures: dict[str, dict[str, object]] = {n: dict(m) for n, (_, m) in results.items()}
    if args.plots:
        from agents.scenarios.plots import write_figures  # matplotlib only when asked

        write_figures({name: trace for name, (trace, _) in results.items()}, args.plots)
    advice = {name: paper_field.advice_episodes(trace) for name, (trace, _) in results.items()}
    if args.json:
        out = {name: {**m, "driver_advice": advice[name]} for name, m in figures.items()}
        print(json.dumps(out, indent=2))
        return
    print(
        f"paper-field: {settings.rows} rows of {settings.row_length_m:.0f} m at 6 km/h, "
        f"U-turns R = {settings.turn_radius_m:.0f} m at 2.2 m/s, right mode, "
        f"λ = {paper_field.LAMBDA_M:.0f} m, robot limit {settings.robot_max_speed_mps} m/s, "
        f"noise 2 cm / 0.3° (seed {settings.seed})"
    )
    print(table(figures))
    for name, episodes in advice.items():
        said = "; ".join(f"{e['from_s']}–{e['to_s']} s: {e['message']}" for e in episodes[:8])
        print(f"driver advice ({name}): {said or 'none'}")


def run_reconfigure(args: argparse.Namespace) -> None:
    result = reconfigure.run(Limits(max_speed_mps=args.robot_max_speed))
    if args.json:
        print(json.dumps(result, indent=2))
        return
    strip = result["uncovered_strip"]
    print("reconfigure: tractor + A ('right', 1) + B ('right', 2), width 7 m; A leaves to charge")
    for key, value in result.items():
        if key == "uncovered_strip" and isinstance(strip, dict):
            value = strip["message"]
        print(f"  {key:<28}{value}")


def main(argv: list[str] | None = None) -> None:
    args = parse(sys.argv[1:] if argv is None else argv)
    if args.scenario == "paper-field":
        run_paper_field(args)
    else:
        run_reconfigure(args)


if __name__ == "__main__":
    main()
