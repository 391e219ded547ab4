"""python manage.py import_field FILE --farm SLUG [--name N] [--feature NAME] [--json]

FILE is a field file, a TASKDATA.XML (the XFR files beside it are read
too) or a TASKDATA folder. A file of several fields makes one field each;
--feature picks some by the file's names, --name names a one-field file.
"""

import json
from pathlib import Path
from typing import Any

from django.core.management.base import BaseCommand, CommandError, CommandParser

from tasks.formats import FileProblem
from tasks.imports import check_upload_size, import_fields
from tasks.management.commands.import_route import farm_by_slug, file_with_companions


class Command(BaseCommand):
    help = "Import field boundaries (GeoJSON, KML/KMZ, zipped shapefile, ISOXML) into a farm."

    def add_arguments(self, parser: CommandParser) -> None:
        parser.add_argument("file", type=Path, help="the file, or an ISOXML TASKDATA folder")
        parser.add_argument("--farm", required=True, help="the farm's slug")
        parser.add_argument("--name", help="the field's name (a file of one field)")
        parser.add_argument(
            "--feature",
            action="append",
            metavar="NAME",
            help="import only the file's field of this name (may be given more than once)",
        )
        parser.add_argument("--headland", type=float, help="headland width in metres")
        parser.add_argument("--json", action="store_true", help="print the result as JSON")

    def handle(self, *args, **options) -> None:
        farm = farm_by_slug(options["farm"])
        path: Path = options["file"]
        try:
            main, data, companions = file_with_companions(path, check_upload_size)
            fields, parsed = import_fields(
                farm=farm,
                data=data,
                filename=main.name,
                name=options["name"],
                only=options["feature"],
                headland_m=options["headland"],
                companions=companions,
            )
        except FileProblem as problem:
            raise CommandError(f"{path.name}: {problem}") from None
        results: list[dict[str, Any]] = [
            {
                "name": field.name,
                "area_ha": round(field.area_ha, 4),
                "warnings": found.warnings,
                "id": field.id,
                "holes": found.holes,
            }
            for field, found in zip(fields, parsed.fields, strict=True)
        ]
        if options["json"]:
            self.stdout.write(
                json.dumps(
                    {"fields": results, "format": parsed.format, "warnings": parsed.warnings}
                )
            )
            return
        for result in results:
            self.stdout.write(
                f"Field '{result['name']}' (id {result['id']}): {result['area_ha']:.2f} ha, "
                f"read as {parsed.format}"
            )
            for warning in result["warnings"]:
                self.stdout.write(f"  warning: {warning}")
