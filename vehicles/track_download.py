"""A vehicle's recorded track as a streamed GPX download: for the vehicles API
(`track.gpx`) and the files page's export (tasks/uploads.py) alike."""

from collections.abc import AsyncIterator, Iterator
from datetime import datetime

from asgiref.sync import sync_to_async
from django.core.handlers.asgi import ASGIRequest
from django.http import HttpRequest, StreamingHttpResponse
from rest_framework.request import Request

from vehicles import tracks
from vehicles.models import Vehicle

GPX_MEDIA_TYPE = "application/gpx+xml"


def gpx_download(
    request: HttpRequest | Request, vehicle: Vehicle, start: datetime | None, end: datetime | None
) -> StreamingHttpResponse:
    """The recorded track as a streamed GPX file."""
    response = StreamingHttpResponse(
        _streamed(request, tracks.gpx(vehicle, start, end)), content_type=GPX_MEDIA_TYPE
    )
    response["Content-Disposition"] = (
        f'attachment; filename="{tracks.gpx_filename(vehicle, start)}"'
    )
    return response


def _streamed(
    request: HttpRequest | Request, chunks: Iterator[bytes]
) -> Iterator[bytes] | AsyncIterator[bytes]:
    """Under ASGI a plain iterator would be read to the end before the first byte goes
    out (Django consumes it into a list), so there each chunk is fetched on the
    request's own thread, where its database connection is."""
    django_request: HttpRequest = getattr(request, "_request", request)
    if not isinstance(django_request, ASGIRequest):
        return chunks

    async def chunked() -> AsyncIterator[bytes]:
        step = sync_to_async(_next_chunk, thread_sensitive=True)
        while (chunk := await step(chunks)) is not None:
            yield chunk

    return chunked()


def _next_chunk(chunks: Iterator[bytes]) -> bytes | None:
    return next(chunks, None)
