import json
from io import StringIO
from pathlib import Path

import pytest
from django.core.management import call_command
from django.core.management.base import CommandError

from fleet.models import Field

FILES = Path(__file__).resolve().parent / "files"


def run(*args) -> dict:
    out = StringIO()
    call_command("import_field", *map(str, args), stdout=out)
    return json.loads(out.getvalue())


@pytest.mark.parametrize(
    "name, fmt",
    [
        ("field_hole.geojson", "geojson"),
        ("field.kml", "kml"),
        ("field.kmz", "kmz"),
        ("field_shp.zip", "shapefile"),
        ("field_utm32_shp.zip", "shapefile"),
        ("TASKDATA.XML", "isoxml"),
    ],
)
def test_every_boundary_format_becomes_a_field_with_its_hole(world, name, fmt):
    result = run(FILES / name, "--farm", "farm-a", "--name", f"North {fmt}", "--json")

    assert result["format"] == fmt
    [made] = result["fields"]
    assert made["area_ha"] == pytest.approx(5.96, abs=0.02)
    field = Field.objects.get(farm=world.farm_a, name=f"North {fmt}")
    assert field.area_ha == pytest.approx(made["area_ha"], abs=1e-4)
    assert len(field.boundary["coordinates"][1]) == 5  # the hole, closed


def test_the_partfield_name_is_the_fields_name(world):
    result = run(FILES / "TASKDATA.XML", "--farm", "farm-a", "--headland", "18", "--json")

    field = Field.objects.get(pk=result["fields"][0]["id"])
    assert (field.name, field.headland_m) == ("Barley north", 18.0)


def test_a_name_already_taken_is_refused_and_nothing_changes(world):
    with pytest.raises(CommandError, match="has the name of the farm's field 'Storåker'"):
        run(FILES / "field.kml", "--farm", "farm-a", "--name", "Storåker")

    assert Field.objects.filter(farm=world.farm_a).count() == 1


def test_a_bow_tie_is_refused_with_the_reason_and_nothing_is_stored(world, tmp_path):
    bow = tmp_path / "bow.geojson"
    ring = [[10.61, 60.87], [10.62, 60.88], [10.62, 60.87], [10.61, 60.88], [10.61, 60.87]]
    bow.write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))

    with pytest.raises(CommandError, match="bow.geojson: geometry: the boundary is not a valid"):
        run(bow, "--farm", "farm-a")

    assert Field.objects.filter(farm=world.farm_a).count() == 1


def test_a_route_file_is_no_field(world):
    with pytest.raises(CommandError, match="holds a route, not a field boundary"):
        run(FILES / "mission.waypoints", "--farm", "farm-a")


def test_a_field_beyond_the_farms_fence_is_kept_with_a_warning(world, tmp_path):
    far = tmp_path / "far.geojson"
    ring = [[10.70, 60.90], [10.71, 60.90], [10.71, 60.91], [10.70, 60.91], [10.70, 60.90]]
    far.write_text(json.dumps({"type": "Polygon", "coordinates": [ring]}))

    result = run(far, "--farm", "farm-a", "--json")

    assert result["fields"][0]["warnings"] == ["part of the field lies outside the farm's fence"]
