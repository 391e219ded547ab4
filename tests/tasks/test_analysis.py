"""Session analysis of a Follow leader task: figures-of-merit from recorded telemetry, pages."""

import math
import re
from datetime import UTC, datetime, timedelta

import numpy as np
import orjson
import pytest
from django.core.cache import cache
from django.core.files.storage import default_storage
from django.test import Client

from tasks import analysis, jobs
from tasks.models import State, Task
from tests.conftest import FARM_A_LAT, FARM_A_LON
from vehicles.models import TelemetrySample

START = datetime(2026, 6, 1, 10, 0, tzinfo=UTC)
SPEED_MPS = 1.6
DRIVE_S = 50.0
RATE_HZ = 5.0


@pytest.fixture(autouse=True)
def fresh_cache():
    cache.clear()


def follow_task(world, state=State.SUCCEEDED, mode="right", lambda_m=7.0, controller="default"):
    return Task.objects.create(
        vehicle=world.robot,
        kind="follow_leader",
        leader=world.tractor,
        params={
            "leader_id": world.tractor.id,
            "mode": mode,
            "lambda_m": lambda_m,
            "controller": controller,
        },
        state=state,
        revision=Task.objects.filter(vehicle=world.robot).count() + 1,
        created_at=START - timedelta(seconds=5),
        started_at=START,
        finished_at=None
        if state in (State.RUNNING, State.SENT)
        else START + timedelta(seconds=200),
        expires_at=START + timedelta(hours=1),
    )


def record(vehicle, frame, poses, boot="b1", offset_s=0.0):
    """poses: [(t_s, x, y, theta, speed)] in UTM metres -> stored samples."""
    rows = []
    for seq, (t_s, x, y, theta, speed) in enumerate(poses):
        lat, lon = frame.to_latlon(x, y)
        rows.append(
            TelemetrySample(
                vehicle=vehicle,
                boot_id=boot,
                seq=seq,
                t=START + timedelta(seconds=t_s + offset_s),
                lat=lat,
                lon=lon,
                heading=frame.true_from_theta(theta, lat, lon),  # true, as on the wire
                speed=speed,
                battery=80.0,
                state="x",
                extras={"saturated": False, "slot_error_m": 0.0},
            )
        )
    TelemetrySample.objects.bulk_create(rows)


def straight_north(world, robot_right_m: float, robot_offset_s: float = 0.1, behind_m: float = 0.0):
    """The tractor drives north through the field; the robot robot_right_m to its right.

    The robot samples fall between the tractor's (offset by 0.1 s), so the leader
    must be interpolated onto them.
    """
    frame = world.farm_a.frame()
    x0, y0 = frame.to_xy(FARM_A_LAT + 0.0022, FARM_A_LON)  # inside the field Storåker
    steps = int(DRIVE_S * RATE_HZ)
    north = math.pi / 2
    tractor = [
        (i / RATE_HZ, x0, y0 + SPEED_MPS * i / RATE_HZ, north, SPEED_MPS) for i in range(steps)
    ]
    robot = [
        (
            t + robot_offset_s,
            x0 + robot_right_m,
            y0 + SPEED_MPS * (t + robot_offset_s) - behind_m,
            north,
            SPEED_MPS,
        )
        for t, *_ in tractor[:-1]
    ]
    record(world.tractor, frame, tractor, "lead")
    record(world.robot, frame, robot, "robot")


@pytest.mark.parametrize("controller", ["default", "paper"])
def test_a_robot_exactly_at_t_ref_on_a_straight_has_no_slot_error(world, controller):
    straight_north(world, robot_right_m=7.0)
    merit = analysis.figures_of_merit(
        analysis.load_session(follow_task(world, controller=controller))
    )
    assert merit["rms_slot_error_straight_m"] < 0.01
    assert merit["max_slot_error_straight_m"] < 0.02
    assert merit["mean_leader_distance_m"] == pytest.approx(7.0, abs=0.02)
    assert merit["min_separation_m"] == pytest.approx(7.0, abs=0.02)
    assert merit["rms_heading_error_deg"] < 0.01
    assert merit["max_slot_error_turn_m"] is None and merit["turns"] == 0
    assert merit["saturated_fraction"] == 0.0
    assert merit["rms_reported_slot_error_straight_m"] == 0.0  # what the robot itself sent


def test_a_robot_one_metre_off_its_slot_shows_one_metre(world):
    straight_north(world, robot_right_m=8.0)
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world)))
    assert merit["rms_slot_error_straight_m"] == pytest.approx(1.0, abs=0.01)
    assert merit["max_slot_error_straight_m"] == pytest.approx(1.0, abs=0.01)
    assert merit["mean_leader_distance_m"] == pytest.approx(8.0, abs=0.02)


def test_the_offset_from_the_kept_slot_splits_into_along_and_cross_track(world):
    straight_north(world, robot_right_m=7.1, behind_m=0.15)  # 0.1 m out, 0.15 m behind
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world)))
    assert merit["rms_cross_track_straight_m"] == pytest.approx(0.1, abs=0.005)
    assert merit["rms_along_track_straight_m"] == pytest.approx(0.15, abs=0.01)
    assert merit["mean_along_track_straight_m"] == pytest.approx(-0.15, abs=0.01)


def test_the_along_and_cross_track_figures_count_from_the_join(world):
    frame = world.farm_a.frame()
    x0, y0 = frame.to_xy(FARM_A_LAT + 0.0022, FARM_A_LON)
    north = math.pi / 2
    tractor, robot = [], []
    for i in range(int(DRIVE_S * RATE_HZ)):
        t = i / RATE_HZ
        tractor.append((t, x0, y0 + SPEED_MPS * t, north, SPEED_MPS))
        behind_m = max(0.0, 10.0 - 0.5 * t)  # catching up from 10 m behind, joined at 20 s
        robot.append((t + 0.1, x0 + 7.0, y0 + SPEED_MPS * (t + 0.1) - behind_m, north, 2.0))
    record(world.tractor, frame, tractor, "lead")
    record(world.robot, frame, robot[:-1], "robot")
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world)))
    assert merit["joined_after_s"] == pytest.approx(19.6, abs=0.5)
    assert merit["rms_along_track_straight_m"] < 0.01  # the approach is not counted
    assert merit["rms_slot_error_straight_m"] < 0.01  # nor in the slot error


JOIN_AT_S, FAR_DRIVE_S = 40.0, 90.0
FAR_EAST_M, FAR_SOUTH_M = 50.0, 30.0


def robot_drives_in_from_far_off(world) -> float:
    """The tractor drives north; the robot starts 50 m east and 30 m south of its slot,
    drives straight to it (reached at 40 s), then keeps it exactly. Returns the drive's m."""
    frame = world.farm_a.frame()
    x0, y0 = frame.to_xy(FARM_A_LAT + 0.0022, FARM_A_LON)
    north = math.pi / 2
    start = np.array([x0 + 7.0 + FAR_EAST_M, y0 - FAR_SOUTH_M])
    meet = np.array([x0 + 7.0, y0 + SPEED_MPS * JOIN_AT_S])
    heading = math.atan2(*(meet - start)[::-1])
    tractor, robot = [], []
    for i in range(int(FAR_DRIVE_S * RATE_HZ)):
        t = i / RATE_HZ
        tractor.append((t, x0, y0 + SPEED_MPS * t, north, SPEED_MPS))
        ts = t + 0.1
        if ts < JOIN_AT_S:
            x, y = start + (meet - start) * ts / JOIN_AT_S
            robot.append((ts, x, y, heading, float(np.hypot(*(meet - start))) / JOIN_AT_S))
        else:
            robot.append((ts, x0 + 7.0, y0 + SPEED_MPS * ts, north, SPEED_MPS))
    record(world.tractor, frame, tractor, "lead")
    record(world.robot, frame, robot[:-1], "robot")
    return float(np.hypot(*(meet - start)))


@pytest.mark.parametrize("controller", ["default", "paper"])
def test_the_drive_to_the_slot_is_the_join_and_not_counted_as_following(world, controller):
    driven_m = robot_drives_in_from_far_off(world)
    merit = analysis.figures_of_merit(
        analysis.load_session(follow_task(world, controller=controller))
    )
    # The join: from the task's start until it first held its place, and how far it drove.
    assert merit["join_s"] == pytest.approx(JOIN_AT_S, abs=0.4)
    assert merit["join_distance_m"] == pytest.approx(driven_m, abs=1.0)
    assert driven_m > 100.0
    # The following: in its slot, none of the 100 m drive in its figures (the worst is the
    # join's last sample, under 0.2 m by the join's own rule).
    assert merit["max_slot_error_straight_m"] < 0.2
    assert merit["rms_slot_error_straight_m"] < 0.02
    assert merit["rms_reported_slot_error_straight_m"] == 0.0
    assert merit["rms_heading_error_deg"] < 2.5  # the join's last sample still heads in
    assert merit["mean_leader_distance_m"] == pytest.approx(7.0, abs=0.02)
    # The closest it came is a safety figure: over the whole session, the drive included.
    assert merit["min_separation_m"] == pytest.approx(7.0, abs=0.05)


def test_a_robot_that_never_held_its_place_has_no_join_and_is_judged_on_everything(world):
    straight_north(world, robot_right_m=8.0)  # a metre wide all the way
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world)))
    assert merit["join_s"] is None and merit["join_distance_m"] is None
    assert merit["joined_after_s"] is None
    assert merit["rms_slot_error_straight_m"] == pytest.approx(1.0, abs=0.01)


def test_a_standing_robots_gnss_jitter_is_not_counted_as_driving():
    rng = np.random.default_rng(7)
    standing = rng.normal(0.0, 0.02, (300, 2))  # a minute at 5 Hz, 2 cm of jitter
    assert analysis.path_length_m(standing) < 0.1
    t = np.arange(0, 60, 0.2)
    driving = np.column_stack([t * 2.0, np.zeros(len(t))]) + rng.normal(0.0, 0.02, (300, 2))
    assert analysis.path_length_m(driving) == pytest.approx(2.0 * t[-1], abs=0.5)


def test_the_left_mode_puts_t_ref_on_the_other_side(world):
    straight_north(world, robot_right_m=-7.0)
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world, mode="left")))
    assert merit["rms_slot_error_straight_m"] < 0.01


def test_rows_count_as_straight_only_after_the_settle_window():
    t = np.arange(100) * 0.2  # 20 s at 5 Hz
    turning = (np.arange(100) >= 25) & (np.arange(100) < 35)  # 5.0 to 6.8 s
    mask = analysis.straight_mask(t, turning)
    assert not mask[:84].any()  # the first 10 s, the turn, and 10 s after its last sample
    assert mask[84:].all()
    assert analysis.turn_ends(turning) == [35]


def test_an_unfinished_or_other_task_is_not_analysed_with_a_reason(world):
    straight_north(world, robot_right_m=7.0)
    with pytest.raises(analysis.NotAnalysable, match="still running"):
        analysis.load_session(follow_task(world, state=State.RUNNING))
    waypoints = Task.objects.create(
        vehicle=world.robot,
        kind="follow_waypoints",
        state="succeeded",
        revision=9,
        finished_at=START,
        expires_at=START,
    )
    with pytest.raises(analysis.NotAnalysable, match="not Follow leader"):
        analysis.load_session(waypoints)


def test_too_few_samples_says_how_many(world):
    task = follow_task(world)
    with pytest.raises(analysis.NotAnalysable, match="too few samples"):
        analysis.load_session(task)
    assert analysis.analyse_session(task)["error"].startswith("too few samples")


def test_the_job_shell_stores_the_figures_of_merit(world, settings, tmp_path):
    settings.MEDIA_ROOT = tmp_path
    straight_north(world, robot_right_m=8.0)
    task = follow_task(world)
    stored = orjson.loads(default_storage.open(jobs.render_session_analysis(task.id)).read())
    assert stored["task"] == task.id
    assert stored["metrics"]["rms_slot_error_straight_m"] == pytest.approx(1.0, abs=0.01)


# --- pages --------------------------------------------------------------------------------


def browser_as(user) -> Client:
    client = Client()
    client.force_login(user)
    return client


def test_a_viewer_reads_the_list_the_page_and_the_figures(world):
    straight_north(world, robot_right_m=8.0)
    task = follow_task(world)
    running = follow_task(world, state=State.RUNNING)
    client = browser_as(world.viewer)
    listing = client.get("/farms/farm-a/analysis/")
    assert listing.status_code == 200
    assert f"/farms/farm-a/tasks/{task.id}/analysis/" in listing.content.decode()
    assert f"/tasks/{running.id}/analysis/" not in listing.content.decode()
    page = client.get(f"/farms/farm-a/tasks/{task.id}/analysis/")
    assert page.status_code == 200
    groups = dict(page.context["metric_groups"])
    following = groups["Following, the whole session (it never held its place)"]
    assert following[0][:2] == ("Slot error in the rows, rms", "1 m")
    # In the farmer's words first, the research figures below.
    said = page.content.decode()
    assert said.index('id="in-words"') < said.index('class="merits"')
    assert page.context["summary"][:2] == [
        "It never settled into its place (within 20 cm for 2 s), "
        "so the figures below count the whole session.",
        "In the rows it was up to 1 m from its place.",
    ]
    for name in ("figure13", "figure15"):
        png = client.get(f"/farms/farm-a/tasks/{task.id}/analysis/{name}.png")
        assert png.status_code == 200 and png["Content-Type"] == "image/png"
        assert png.content.startswith(b"\x89PNG")


def _row(page, key: str) -> str:
    """A research table row's label and value as the page shows them."""
    html = page.content.decode()
    row = html[html.index(f'data-metric="{key}"') :]
    return row[: row.index("</tr>")]


@pytest.mark.parametrize(
    ("language", "join", "then", "time_row"),
    [
        (
            "en",
            "It reached its place after 40 s and 106 m of driving.",
            r"After that it kept its place within (\d+) cm in the rows\.",
            ("Time to reach its place", ">39.9 s<"),
        ),
        (
            "nb",
            "Den kom på plass etter 40 s og 106 m kjøring.",
            r"Etter det holdt den plassen sin innenfor (\d+) cm i radene\.",
            ("Tid til den kom på plass", ">39,9 s<"),
        ),
    ],
)
def test_the_page_tells_the_join_apart_from_the_following(world, language, join, then, time_row):
    robot_drives_in_from_far_off(world)
    task = follow_task(world)
    page = browser_as(world.viewer).get(
        f"/farms/farm-a/tasks/{task.id}/analysis/", headers={"accept-language": language}
    )
    assert page.status_code == 200
    summary = page.context["summary"]
    assert summary[0] == join
    kept = re.fullmatch(then, summary[1])  # the following's worst, not the drive's 50 m
    assert kept and int(kept[1]) < 20
    assert all(part in _row(page, "join_s") for part in time_row)
    assert ">106 m<" in _row(page, "join_distance_m")
    for name in analysis.FIGURES:  # the join shaded and marked
        png = browser_as(world.viewer).get(f"/farms/farm-a/tasks/{task.id}/analysis/{name}.png")
        assert png.status_code == 200 and png.content.startswith(b"\x89PNG")


def test_the_page_says_plainly_when_the_robot_never_held_its_place(world):
    straight_north(world, robot_right_m=8.0)
    task = follow_task(world)
    for language, never, word in [
        ("en", "It never settled into its place", "never"),
        ("nb", "Den kom aldri på plass", "aldri"),
    ]:
        page = browser_as(world.viewer).get(
            f"/farms/farm-a/tasks/{task.id}/analysis/", headers={"accept-language": language}
        )
        assert page.context["summary"][0].startswith(never)
        assert f">{word}<" in _row(page, "join_s")
        assert ">—<" in _row(page, "join_distance_m")


def test_the_farmers_words_tell_the_join_first_and_the_rows_after_it():
    from tasks.analysis_pages import in_words

    following = {"max_slot_error_straight_m": 0.04, "min_separation_m": 5.3, "turns": 0}
    joined = {"join_s": 107.0, "joined_after_s": 106.8, "join_distance_m": 240.4}
    assert in_words(following | joined) == [
        "It reached its place after 1 min 47 s and 240 m of driving.",
        "After that it kept its place within 4 cm in the rows.",
        "It was never closer than 5.3 m to the tractor.",
    ]
    at_once = {"join_s": 0.1, "joined_after_s": 0.0, "join_distance_m": 0.0}
    assert in_words(following | at_once)[:2] == [
        "It was in its place from the start.",
        "It kept its place within 4 cm in the rows.",
    ]
    never = {"join_s": None, "joined_after_s": None, "join_distance_m": None}
    assert in_words(following | never)[:2] == [
        "It never settled into its place (within 20 cm for 2 s), "
        "so the figures below count the whole session.",
        "In the rows it was up to 0.04 m from its place.",
    ]


def test_a_join_time_reads_in_minutes_and_seconds():
    from tasks.analysis_pages import duration

    assert duration(47.2) == "47 s"
    assert duration(107.0) == "1 min 47 s"
    assert duration(720.4) == "12 min"


def test_a_figure_is_computed_once(world, monkeypatch):
    straight_north(world, robot_right_m=7.0)
    task = follow_task(world)
    drawn = []
    real = analysis.figure_13_png
    monkeypatch.setattr(analysis, "figure_13_png", lambda s: drawn.append(1) or real(s))
    client = browser_as(world.owner)
    for _ in range(2):
        assert client.get(f"/farms/farm-a/tasks/{task.id}/analysis/figure13.png").status_code == 200
    assert drawn == [1]


def test_another_farms_task_is_a_404_and_a_stranger_must_log_in(world):
    straight_north(world, robot_right_m=7.0)
    task = follow_task(world)
    outsider = browser_as(world.outsider)
    assert outsider.get(f"/farms/farm-a/tasks/{task.id}/analysis/").status_code == 404
    assert outsider.get(f"/farms/farm-b/tasks/{task.id}/analysis/").status_code == 404
    assert outsider.get(f"/farms/farm-b/tasks/{task.id}/analysis/figure13.png").status_code == 404
    assert outsider.get("/farms/farm-a/analysis/").status_code == 404
    anonymous = Client().get(f"/farms/farm-a/tasks/{task.id}/analysis/")
    assert anonymous.status_code == 302 and "/login/" in anonymous["Location"]


def test_the_page_says_clearly_why_there_is_no_analysis(world):
    running = follow_task(world, state=State.RUNNING)
    page = browser_as(world.owner).get(f"/farms/farm-a/tasks/{running.id}/analysis/")
    assert page.status_code == 200
    assert "No analysis: task" in page.content.decode() and "still running" in page.content.decode()
    empty = follow_task(world, state=State.CANCELLED)
    page = browser_as(world.owner).get(f"/farms/farm-a/tasks/{empty.id}/analysis/")
    assert "too few samples" in page.content.decode()
    figure = browser_as(world.owner).get(f"/farms/farm-a/tasks/{empty.id}/analysis/figure15.png")
    assert figure.status_code == 404


ROW_S, TURN_R_M = 40.0, 8.0


def leader_with_a_u_turn(t: float, x0: float, y0: float) -> tuple[float, float, float]:
    """North for 40 s, a right U-turn of R = 8 m, then south: (x, y, theta)."""
    turn_s = math.pi * TURN_R_M / SPEED_MPS
    top = y0 + SPEED_MPS * ROW_S
    if t < ROW_S:
        return x0, y0 + SPEED_MPS * t, math.pi / 2
    if t < ROW_S + turn_s:
        phi = math.pi - SPEED_MPS / TURN_R_M * (t - ROW_S)
        return (
            x0 + TURN_R_M + TURN_R_M * math.cos(phi),
            top + TURN_R_M * math.sin(phi),
            phi - math.pi / 2,
        )
    return x0 + 2 * TURN_R_M, top - SPEED_MPS * (t - ROW_S - turn_s), -math.pi / 2


def u_turn_drive(world, off_until_s: float | None = None, off_from_start=False) -> float:
    """The robot on equation (3)'s right point throughout, or 1 m wide of it after the turn
    (from the start if off_from_start) until off_until_s seconds after the turn ends.
    Returns when the turn ends."""
    from agents.control.reference import LeaderState, reference_point

    frame = world.farm_a.frame()
    x0, y0 = frame.to_xy(FARM_A_LAT + 0.0022, FARM_A_LON)
    turn_end_s = ROW_S + math.pi * TURN_R_M / SPEED_MPS
    times = [i / RATE_HZ for i in range(int((turn_end_s + ROW_S) * RATE_HZ))]
    tractor, robot = [], []
    for t in times:
        x, y, theta = leader_with_a_u_turn(t, x0, y0)
        tractor.append((t, x, y, theta, SPEED_MPS))
        wide = (
            off_until_s is not None
            and (off_from_start or turn_end_s <= t)
            and t < turn_end_s + off_until_s
        )
        rx, ry = reference_point(LeaderState(x, y, theta), "right", 8.0 if wide else 7.0)
        robot.append((t, rx, ry, theta, SPEED_MPS))
    record(world.tractor, frame, tractor, "lead")
    record(world.robot, frame, robot[:-1], "robot", offset_s=0.0)
    return turn_end_s


def test_a_u_turn_is_found_from_the_leaders_track_and_an_exact_follower_is_back_at_once(world):
    u_turn_drive(world)
    session = analysis.load_session(follow_task(world, controller="paper"))
    merit = analysis.figures_of_merit(session)
    turning_s = session.in_turn.sum() / RATE_HZ
    assert math.pi * TURN_R_M / SPEED_MPS - 1 < turning_s < math.pi * TURN_R_M / SPEED_MPS + 4
    assert merit["turns"] == 1 and merit["reconverge_s"] == 0.0
    assert merit["reconverge_per_turn_s"] == [0.0]
    assert merit["max_slot_error_turn_m"] < 0.05 and merit["rms_slot_error_straight_m"] < 0.01


def test_reconvergence_counts_from_the_turns_end_until_the_error_stays_small(world):
    u_turn_drive(world, off_until_s=5.0)
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world, controller="paper")))
    assert 3.0 <= merit["reconverge_s"] <= 5.2


def test_a_turn_the_tractor_made_before_the_robot_joined_is_not_judged(world):
    turn_end_s = u_turn_drive(world, off_until_s=5.0, off_from_start=True)
    merit = analysis.figures_of_merit(analysis.load_session(follow_task(world, controller="paper")))
    assert merit["join_s"] == pytest.approx(turn_end_s + 5.0, abs=0.5)
    assert merit["turns"] == 0 and merit["reconverge_per_turn_s"] == []
    assert merit["max_slot_error_turn_m"] is None  # the turn was part of the join
    assert merit["rms_slot_error_straight_m"] < 0.01
