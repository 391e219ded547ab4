"""python manage.py import_route FILE --farm SLUG [--name NAME] [--json]"""

import json
from pathlib import Path

from django.core.management.base import BaseCommand, CommandError, CommandParser

from fleet.models import Farm, Field
from tasks.formats import FileProblem
from tasks.imports import check_upload_size, import_route
from tasks.models import Purpose


class Command(BaseCommand):
    help = "Import a waypoint file (CSV, GeoJSON, GPX, KML/KMZ, QGC, ISOXML) as a farm's route."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("file", type=Path)
        parser.add_argument("--farm", required=True, help="the farm's slug")
        parser.add_argument("--name", help="the route's name (default: from the file)")
        parser.add_argument("--purpose", default=Purpose.WORK, choices=Purpose.values)
        parser.add_argument("--field", help="the field the route leads to or works (name)")
        parser.add_argument("--json", action="store_true", help="print the result as JSON")

    def handle(self, *args, **options) -> None:
        farm = farm_by_slug(options["farm"])
        field = field_by_name(farm, options["field"]) if options["field"] else None
        path: Path = options["file"]
        try:
            check_upload_size(file_size(path))
            route, parsed = import_route(
                farm=farm,
                data=path.read_bytes(),
                filename=path.name,
                name=options["name"],
                purpose=options["purpose"],
                field=field,
            )
        except FileProblem as problem:
            raise CommandError(f"{path.name}: {problem}") from None
        result = {
            "waypoints": len(parsed.points),
            "length_m": round(parsed.length_m, 2),
            "format": parsed.format,
            "warnings": parsed.warnings,
        }
        if options["json"]:
            self.stdout.write(json.dumps({**result, "id": route.id, "name": route.name}))
            return
        self.stdout.write(
            f"Route '{route.name}' (id {route.id}): {result['waypoints']} waypoints, "
            f"{result['length_m']:,.0f} m, read as {parsed.format}"
        )
        for warning in parsed.warnings:
            self.stdout.write(f"  warning: {warning}")


def farm_by_slug(slug: str) -> Farm:
    farm = Farm.objects.filter(slug=slug).first()
    if farm is None:
        raise CommandError(f"no farm with the slug '{slug}'")
    return farm


def field_by_name(farm: Farm, name: str) -> Field:
    field = Field.objects.filter(farm=farm, name=name).first()
    if field is None:
        raise CommandError(f"the farm '{farm.slug}' has no field called '{name}'")
    return field


def file_size(path: Path) -> int:
    if not path.is_file():
        raise CommandError(f"no such file: {path}")
    return path.stat().st_size
