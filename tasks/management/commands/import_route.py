"""python manage.py import_route FILE --farm SLUG [--name NAME] [--feature LINE] [--json]

A file of several lines (GPX routes, ISOXML guidance lines) gives its first;
--feature picks another by its name.
"""

import json
from collections.abc import Callable, Iterator, Mapping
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
        parser.add_argument("--feature", metavar="LINE", help="the file's line of this name")
        parser.add_argument("--json", action="store_true", help="print the result as JSON")

    def handle(self, *args, **options) -> None:
        farm = farm_by_slug(options["farm"])
        field = field_by_name(farm, options["field"]) if options["field"] else None
        path: Path = options["file"]
        try:
            main, data, companions = file_with_companions(path, check_upload_size)
            route, parsed = import_route(
                farm=farm,
                data=data,
                filename=main.name,
                name=options["name"],
                purpose=options["purpose"],
                field=field,
                line=options["feature"],
                companions=companions,
            )
        except FileProblem as problem:
            raise CommandError(f"{path.name}: {problem}") from None
        result = {
            "waypoints": len(parsed.points),
            "length_m": round(parsed.length_m, 2),
            "format": parsed.format,
            "warnings": parsed.warnings,
            "lines": parsed.lines,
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


def file_with_companions(
    path: Path, check_size: Callable[[int], None]
) -> tuple[Path, bytes, Mapping[str, bytes]]:
    """The file to read, its bytes, and the files beside it (read only when asked for).

    A TASKDATA folder, or its TASKDATA.XML, brings the XFR files beside it.
    """
    if path.is_dir():
        main = next((p for p in sorted(path.iterdir()) if p.name.lower() == "taskdata.xml"), None)
        if main is None:
            raise CommandError(f"{path}: a folder is read only as ISOXML, and has no TASKDATA.XML")
        path = main
    check_size(file_size(path))
    siblings = _Siblings(path, check_size) if path.name.lower() == "taskdata.xml" else {}
    return path, path.read_bytes(), siblings


class _Siblings(Mapping):
    """The .XML files in a TASKDATA.XML's folder, each read only when an XFR names it."""

    def __init__(self, main: Path, check_size: Callable[[int], None]) -> None:
        self.files = {p.name: p for p in main.parent.iterdir() if p.suffix.lower() == ".xml"}
        self.files.pop(main.name, None)
        self.check_size = check_size

    def __getitem__(self, name: str) -> bytes:
        path = self.files[name]
        self.check_size(path.stat().st_size)
        return path.read_bytes()

    def __iter__(self) -> Iterator[str]:
        return iter(self.files)

    def __len__(self) -> int:
        return len(self.files)
