"""Work records from real agent processes over real sockets: a robot covering a field of
the demo farm on a coverage plan, and the Follow leader session's two swaths side by side.

The periodic job that turns samples into records runs here as `manage.py run_jobs
--once`, as `make demo`'s job process runs it every few seconds.
"""

import json

import pytest
from shapely.geometry import shape
from shapely.ops import unary_union

from agents import demo_farm
from fleet.shapes import geodesic_area_m2
from tests.integration.conftest import start_robot, start_tractor, wait_until

pytestmark = pytest.mark.integration

FIELD = "Bekkeåker"  # 180 m x 160 m, south of the yard
WIDTH_M = 10.0  # the robot's battery lasts the plan with some to spare


def field_id(server, name: str) -> int:
    return int(server.query("SELECT id FROM fleet_field WHERE name = ?", name)[0][0])


def samples_of(server, vehicle_id: int) -> int:
    return int(
        server.query(
            "SELECT COUNT(*) FROM vehicles_telemetrysample WHERE vehicle_id = ?", vehicle_id
        )[0][0]
    )


def run_jobs(server) -> None:
    server.manage("run_jobs", "--once")


def day_records(farmer, field: int) -> dict[str, dict]:
    records = farmer.get("/api/v1/work/", field=field, kind="day").json()["results"]
    return {record["vehicle_name"]: record for record in records}


def swaths(farmer, **query) -> tuple[dict[int, object], list[dict]]:
    """The map's swath layer as it would draw it: every piece, by vehicle, and the totals."""
    pieces: dict[int, list] = {}
    totals: dict = {}
    after, more = 0, True
    while more:
        answer = farmer.get("/api/v1/work/areas/", after=after, **query).json()
        for feature in answer["features"]:
            pieces.setdefault(feature["properties"]["vehicle"], []).append(
                shape(feature["geometry"])
            )
        totals |= {(t["field"], t["day"]): t for t in answer["fields"]}
        after, more = answer["last"], answer["more"]
    return {v: unary_union(p) for v, p in pieces.items()}, list(totals.values())


def test_a_robot_on_a_coverage_plan_covers_the_field_once(fleet_server, agents, tmp_path):
    farmer = fleet_server.farmer()
    alsvinn = fleet_server.vehicle_id("Alsvinn")
    field = field_id(fleet_server, FIELD)
    patched = farmer.client.patch(
        f"/api/v1/vehicles/{alsvinn}/",
        json={"implement_width_m": WIDTH_M, "implement_name": "harrow"},
        headers=farmer._headers(),
    )
    assert patched.status_code == 200, patched.text
    plan = farmer.post(
        f"/api/v1/fields/{field}/coverage",
        {"working_width_m": WIDTH_M, "min_turn_radius_m": 0, "headland_m": 0},
    )
    assert plan.status_code == 201, plan.text
    route_id = plan.json()["route"]["id"]
    start_robot(fleet_server, agents, tmp_path, speedup=20.0)
    robot = agents[-1]
    wait_until(lambda: samples_of(fleet_server, alsvinn), 20, "the robot's first report")
    task = farmer.command(alsvinn, "follow_waypoints", route_id=route_id)

    wait_until(lambda: farmer.task(task["id"])["progress"] > 0.4, 240, robot.log_tail())
    run_jobs(fleet_server)  # half-way: the map has part of the field
    _, totals = swaths(farmer, farm="apelsvoll")
    (half_way,) = totals
    assert 0.2 < half_way["share_covered"] < 0.8

    final = wait_until(
        lambda: (t := farmer.task(task["id"]))["state"] in ("succeeded", "failed") and t,
        360,
        f"the end of the plan; agent log:\n{robot.log_tail()}",
    )
    assert final["state"] == "succeeded", final
    assert robot.stop() == 0
    run_jobs(fleet_server)

    record = day_records(farmer, field)["Alsvinn"]
    field_ha = (
        record["worked_area_ha"] / record["share_of_field"] if record["share_of_field"] else 0
    )
    print(
        f"coverage of {FIELD}: {100 * record['share_of_field']:.2f} % covered, "
        f"overlap {100 * record['overlap_ha'] / field_ha:.2f} % of the field"
    )
    assert record["share_of_field"] >= 0.97
    assert record["overlap_ha"] <= 0.03 * field_ha
    assert record["driver"] == "autonomous" and not record["working_inferred"]
    assert record["worked_distance_m"] < record["distance_m"]
    by_vehicle, totals = swaths(farmer, farm="apelsvoll")
    (total,) = totals
    print(
        f"the map: {100 * total['share_covered']:.2f} % covered, "
        f"{100 * total['share_twice']:.2f} % twice"
    )
    assert total["share_covered"] >= 0.97 and total["share_twice"] <= 0.03
    boundary = json.loads(
        fleet_server.query("SELECT boundary FROM fleet_field WHERE id = ?", field)[0][0]
    )
    drawn = by_vehicle[alsvinn].intersection(shape(boundary))
    assert geodesic_area_m2(drawn) / geodesic_area_m2(shape(boundary)) >= 0.97


def test_the_follow_leader_session_records_two_swaths_side_by_side(fleet_server, agents, tmp_path):
    farmer = fleet_server.farmer()
    arvaker, alsvinn = fleet_server.vehicle_id("Arvaker"), fleet_server.vehicle_id("Alsvinn")
    field = field_id(fleet_server, "Storåker")
    tractor = start_tractor(fleet_server, agents, tmp_path, demo_farm.VEHICLES["Arvaker"][2])
    robot = start_robot(fleet_server, agents, tmp_path, speedup=10.0)
    wait_until(
        lambda: fleet_server.query("SELECT m2m_port FROM vehicles_vehicle WHERE id = ?", arvaker)[
            0
        ][0],
        20,
        "the tractor's m2m endpoint",
    )
    farmer.command(alsvinn, "follow_leader", leader_id=arvaker, mode="right", lambda_m=7.0)

    def tractor_progress() -> float:
        rows = fleet_server.query(
            "SELECT extras FROM vehicles_telemetrysample WHERE vehicle_id = ?"
            " ORDER BY id DESC LIMIT 1",
            arvaker,
        )
        return json.loads(rows[0][0]).get("progress", 0.0) if rows and rows[0][0] else 0.0

    # Three of the tractor's ten rows (the road to the field first).
    wait_until(lambda: tractor_progress() > 0.35, 300, robot.log_tail())
    farmer.command(alsvinn, "stop")
    robot.stop()
    tractor.stop()
    run_jobs(fleet_server)

    records = day_records(farmer, field)
    tractor_record, robot_record = records["Arvaker"], records["Alsvinn"]
    assert not tractor_record["working_inferred"]  # the driver's script says when it works
    assert robot_record["working_inferred"]  # a follower does not: inferred
    assert tractor_record["worked_area_ha"] > 0.3 and robot_record["worked_area_ha"] > 0.3
    by_vehicle, (total,) = swaths(farmer, field=field)
    tractor_swath, robot_swath = by_vehicle[arvaker], by_vehicle[alsvinn]
    between = geodesic_area_m2(tractor_swath.intersection(robot_swath))
    each = [geodesic_area_m2(tractor_swath), geodesic_area_m2(robot_swath)]
    print(
        f"Follow leader: tractor {each[0] / 1e4:.3f} ha, robot {each[1] / 1e4:.3f} ha, "
        f"between them {between / 1e4:.4f} ha; records' overlap "
        f"{tractor_record['overlap_ha']:.4f} + {robot_record['overlap_ha']:.4f} ha, "
        f"covered twice {total['twice_ha']:.4f} ha"
    )
    # Side by side: they touch along the rows and overlap in a sliver only.
    assert tractor_swath.distance(robot_swath) == 0
    assert between < 0.15 * min(each)
    # The overlap between them is in the records (with each one's own, in its turns).
    overlap_ha = tractor_record["overlap_ha"] + robot_record["overlap_ha"]
    assert overlap_ha >= 0.8 * between / 1e4
    # A cell covered twice counts once in the map's "covered twice", and once per pass
    # after the first in the records' overlap (a cell of a turn covered three times
    # counts twice there); what lies under both swaths is covered twice.
    assert 0.8 * between / 1e4 <= total["twice_ha"] <= overlap_ha + 0.002
