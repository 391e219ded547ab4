"""The scenarios measure what the issue asks for; these check the figures they produce."""

import json

import pytest

from agents.scenarios import paper_field, reconfigure
from agents.scenarios.__main__ import main


@pytest.fixture(scope="module")
def paper_run() -> dict:
    return paper_field.run()


def test_the_default_controller_meets_the_targets_on_the_papers_drive(paper_run: dict) -> None:
    _, figures = paper_run["default"]
    assert figures["rms_slot_error_straight_m"] <= 0.05
    assert figures["reconverge_s"] is not None and figures["reconverge_s"] <= 10.0
    assert figures["min_separation_m"] >= 2.5
    assert figures["sim_s"] >= 300.0  # the drive the issue asks for, not a shortened one


def test_the_paper_controller_lags_v_over_k_pu_on_the_straights(paper_run: dict) -> None:
    _, figures = paper_run["paper"]
    assert figures["rms_slot_error_straight_m"] == pytest.approx((6 / 3.6) / 0.3, rel=0.05)
    assert figures["reconverge_s"] is None  # it never gets within 0.2 m


def test_both_controllers_drove_the_same_tractor(paper_run: dict) -> None:
    paper, default = paper_run["paper"][0], paper_run["default"][0]
    assert paper.tractor == default.tractor


def test_reconfigure_refills_the_slot_and_keeps_everyone_apart() -> None:
    result = reconfigure.run()
    assert result["new_slots"] == {"B": ("right", 7.0)}
    assert result["headland_reassign_t_s"] > result["leave_t_s"]
    assert result["slot_refilled_t_s"] is not None
    assert result["min_separation_m"] >= 2.5
    strip = result["uncovered_strip"]
    assert strip["kind"] == "uncovered_strip" and strip["length_m"] > 40.0
    assert result["charger_reached_t_s"] is not None


def test_the_command_prints_json_and_writes_the_figures(tmp_path, capsys) -> None:
    main(["paper-field", "--json", "--plots", str(tmp_path)])
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"paper", "default"}
    assert set(paper_field_keys()) <= set(out["default"])
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert pngs == ["figure13_paths.png", "figure15_distance_speed.png"]
    assert all((tmp_path / name).read_bytes()[:4] == b"\x89PNG" for name in pngs)


def paper_field_keys() -> list[str]:
    return [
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
    ]


REALISTIC_FIGURES = {
    "rms_cross_track_straight_m",
    "rms_along_track_straight_m",
    "mean_along_track_straight_m",
    "max_slot_error_turn_m",
    "reconverge_s",
    "min_separation_m",
    "side_switches_after_outage",
    "closest_approach_during_rejoin_m",
}


@pytest.fixture(scope="module")
def realistic_json() -> dict:
    """Two seeds of the realistic link, through the command line, as JSON."""
    import contextlib
    import io

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        main(["paper-field", "--link", "realistic", "--seeds", "2", "--json"])
    return json.loads(out.getvalue())


def test_the_realistic_run_gives_the_worst_seed_and_every_seed_per_controller(realistic_json):
    assert set(realistic_json) == {"default", "paper"}
    for controller in realistic_json.values():
        assert set(controller) == {"worst", "seeds"}
        assert set(controller["worst"]) == REALISTIC_FIGURES
        assert [s["seed"] for s in controller["seeds"]] == [1, 2]
        for seed in controller["seeds"]:
            assert REALISTIC_FIGURES <= set(seed)
        seeds = controller["seeds"]
        assert controller["worst"]["min_separation_m"] == min(s["min_separation_m"] for s in seeds)
        assert controller["worst"]["rms_along_track_straight_m"] == max(
            s["rms_along_track_straight_m"] for s in seeds
        )


def test_on_the_realistic_link_the_default_keeps_its_side_and_its_distance(realistic_json):
    worst = realistic_json["default"]["worst"]
    assert worst["side_switches_after_outage"] == 0
    assert worst["min_separation_m"] >= 3.0
    assert worst["rms_cross_track_straight_m"] <= 0.05


def test_on_the_realistic_link_the_papers_law_still_lags_about_v_over_k_pu(realistic_json):
    # 5.6 m at 6 km/h, a little more with the robot's 5 % slip and the driver's wander.
    assert realistic_json["paper"]["worst"]["mean_along_track_straight_m"] == pytest.approx(
        -(6 / 3.6) / 0.3, rel=0.15
    )
