"""python manage.py import_field FILE --farm SLUG [--name NAME] [--json]"""

import json
from pathlib import Path

from django.core.management.base import BaseCommand, CommandError, CommandParser

from tasks.formats import FileProblem
from tasks.imports import check_upload_size, import_field
from tasks.management.commands.import_route import farm_by_slug, file_size


class Command(BaseCommand):
    help = "Import a field boundary (GeoJSON, KML/KMZ, zipped shapefile, ISOXML) into a farm."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("file", type=Path)
        parser.add_argument("--farm", required=True, help="the farm's slug")
        parser.add_argument("--name", help="the field's name (default: from the file)")
        parser.add_argument("--headland", type=float, help="headland width in metres")
        parser.add_argument("--json", action="store_true", help="print the result as JSON")

    def handle(self, *args, **options) -> None:
        farm = farm_by_slug(options["farm"])
        path: Path = options["file"]
        try:
            check_upload_size(file_size(path))
            field, parsed = import_field(
                farm=farm,
                data=path.read_bytes(),
                filename=path.name,
                name=options["name"],
                headland_m=options["headland"],
            )
        except FileProblem as problem:
            raise CommandError(f"{path.name}: {problem}") from None
        if options["json"]:
            self.stdout.write(
                json.dumps(
                    {
                        "area_ha": round(field.area_ha, 4),
                        "format": parsed.format,
                        "warnings": parsed.warnings,
                        "id": field.id,
                        "name": field.name,
                        "holes": _holes(parsed.boundary),
                    }
                )
            )
            return
        self.stdout.write(
            f"Field '{field.name}' (id {field.id}): {field.area_ha:.2f} ha, read as {parsed.format}"
        )
        for warning in parsed.warnings:
            self.stdout.write(f"  warning: {warning}")


def _holes(boundary) -> int:
    return sum(len(p.interiors) for p in getattr(boundary, "geoms", [boundary]))
