"""The farmer API's query parameters, read strictly: a value that cannot mean what its
parameter means is a 400 naming the parameter (never a 500 from the database finding
out), and a list is paged with a bounded limit and offset."""

import re
from datetime import UTC, datetime

from django.utils.dateparse import parse_datetime
from drf_spectacular.types import OpenApiTypes
from drf_spectacular.utils import OpenApiParameter
from rest_framework.exceptions import ValidationError
from rest_framework.pagination import LimitOffsetPagination

WHOLE = re.compile(r"^[0-9]+$")  # ASCII digits only: int() would also take "٣" and " 3"
SLUG = re.compile(r"^[-a-zA-Z0-9_]{1,50}$")  # fleet.models.Farm.slug
MAX_LIMIT = 1000
BIGINT = 2**63
FLAGS = {"1": True, "true": True, "0": False, "false": False}


def _refuse(name: str, message: str):
    return ValidationError({name: message})


def whole_number(name: str, text: str, *, below: int = BIGINT) -> int:
    """A whole number from 0; one of `below` or more is `below` (a clamp, not a refusal)."""
    if not WHOLE.match(text):
        raise _refuse(name, "must be a whole number of 0 or more")
    return below if len(text) > 18 else min(int(text), below)


def id_param(request, name: str) -> int | None:
    text = request.query_params.get(name)
    if not text:
        return None
    if not WHOLE.match(text) or len(text) > 18:
        raise _refuse(name, "must be the id of a record (a whole number)")
    return int(text)


def farm_param(request) -> str | None:
    """`?farm=<slug>`: another farm's slug and one that exists nowhere read alike (empty)."""
    slug = request.query_params.get("farm")
    if slug and not SLUG.match(slug):
        raise _refuse("farm", "must be a farm's slug (letters, digits, - and _)")
    return slug or None


def choice_param(request, name: str, choices) -> str | None:
    value = request.query_params.get(name)
    if value and value not in choices:
        raise _refuse(name, f"must be one of {', '.join(choices)}")
    return value or None


def flag_param(request, name: str) -> bool:
    value = request.query_params.get(name, "")
    if value and value.lower() not in FLAGS:
        raise _refuse(name, "must be true or false (or 1 or 0)")
    return FLAGS.get(value.lower(), False)


def moment(text: str, *, zone_required: bool = True) -> datetime:
    """An ISO 8601 time as a UTC datetime; ValueError saying why it is none."""
    try:
        value = parse_datetime(text.replace(" ", "+"))  # a '+' in a query arrives as ' '
        if value is None:
            raise ValueError
        if value.tzinfo is None:
            if zone_required:
                raise ValueError("with a time zone (Z for UTC)")
            value = value.replace(tzinfo=UTC)
        return value.astimezone(UTC)
    except (ValueError, OverflowError) as problem:  # no 13th month; a zone past year 9999
        detail = str(problem) if str(problem).startswith("with") else "like 2023-05-10T08:00:00Z"
        raise ValueError(f"must be an ISO 8601 time, {detail}") from None


def time_param(request, name: str) -> datetime | None:
    text = request.query_params.get(name)
    if text is None:
        return None
    try:
        return moment(text)
    except ValueError as problem:
        raise _refuse(name, str(problem)) from None


def filter_parameters(**kinds) -> list[OpenApiParameter]:
    """The schema's description of a list's filters (farm=slug, vehicle=id, ...)."""
    types = {"slug": OpenApiTypes.STR, "id": OpenApiTypes.INT, "flag": OpenApiTypes.BOOL}
    parameters = []
    for name, kind in kinds.items():
        if isinstance(kind, list | tuple):
            parameters.append(OpenApiParameter(name, OpenApiTypes.STR, enum=list(kind)))
        else:
            parameters.append(
                OpenApiParameter(
                    name, types[kind], pattern=SLUG.pattern if kind == "slug" else None
                )
            )
    return parameters


class BoundedPagination(LimitOffsetPagination):
    """limit 1..1000 (more is taken as 1000), offset from 0 (past the end: an empty
    page); anything else a 400 naming it. DRF's own took a limit or offset of any size
    to the database (a 500) and answered a bad one with the first page."""

    max_limit = MAX_LIMIT

    def get_limit(self, request) -> int | None:
        text = request.query_params.get(self.limit_query_param)
        if text is None:
            return self.default_limit
        limit = whole_number(self.limit_query_param, text, below=self.max_limit or MAX_LIMIT)
        if limit < 1:
            raise _refuse(self.limit_query_param, f"must be from 1 to {self.max_limit}")
        return limit

    def get_offset(self, request) -> int:
        text = request.query_params.get(self.offset_query_param)
        if text is None:
            return 0
        # Counted before the offset is read: past the end is the end.
        return whole_number(self.offset_query_param, text, below=self.count or 0)

    def get_schema_operation_parameters(self, view) -> list[dict]:
        limit, offset = super().get_schema_operation_parameters(view)
        limit["schema"] |= {"minimum": 1, "maximum": self.max_limit}
        offset["schema"] |= {"minimum": 0}
        return [limit, offset]
