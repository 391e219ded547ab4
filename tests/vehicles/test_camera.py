"""POST /api/agent/v1/camera keeps the latest frame; the farmer reads it. Only a real
JPEG of a sensible size is kept: its header is decoded, not just its first bytes."""

import io
import struct

import pytest
from PIL import Image

from vehicles.models import CameraFrame

URL = "/api/agent/v1/camera"


def jpeg(width: int = 64, height: int = 48, colour=(90, 130, 60)) -> bytes:
    out = io.BytesIO()
    Image.new("RGB", (width, height), colour).save(out, format="JPEG", quality=70)
    return out.getvalue()


def png() -> bytes:
    out = io.BytesIO()
    Image.new("RGB", (64, 48)).save(out, format="PNG")
    return out.getvalue()


def with_size_in_header(data: bytes, width: int, height: int) -> bytes:
    """The same JPEG with its frame header (SOF0) claiming another size."""
    at = data.index(b"\xff\xc0") + 5  # marker, length (2), precision (1)
    return data[:at] + struct.pack(">HH", height, width) + data[at + 4 :]


def post(world, body: bytes, content_type: str = "image/jpeg"):
    return world.agent(world.tractor_key).post(URL, body, content_type=content_type)


def test_it_keeps_only_the_latest_frame(world):
    assert post(world, jpeg()).status_code == 204
    newer = jpeg(colour=(200, 10, 10))
    post(world, newer)
    assert CameraFrame.objects.count() == 1
    response = world.client(world.viewer).get(f"/api/v1/vehicles/{world.tractor.id}/camera/")
    assert response.status_code == 200 and response.content == newer


@pytest.mark.parametrize(
    "body",
    [
        b"GIF89a...",
        b"",
        b"\xff\xd8\xff" + b"\x00" * 100 + b"\xff\xd9",  # the JPEG magic, then nothing of one
        b"\xff\xd8\xff\xe0" + b"garbage" * 1000,
        jpeg()[:200],  # cut short
        png(),
    ],
    ids=["gif", "empty", "magic-only", "garbage", "truncated", "png"],
)
def test_it_refuses_what_is_not_a_whole_jpeg_with_a_400(world, body):
    response = post(world, body)
    assert response.status_code == 400
    assert "JPEG" in response.json()["error"]
    assert CameraFrame.objects.count() == 0


def test_a_frame_larger_than_the_limit_in_pixels_is_refused_before_it_is_decoded(world):
    response = post(world, with_size_in_header(jpeg(), 60_000, 60_000))
    assert response.status_code == 400
    assert "4096" in response.json()["error"]
    assert CameraFrame.objects.count() == 0


@pytest.mark.parametrize("content_type", ["text/plain", "image/png", "application/octet-stream"])
def test_it_takes_image_jpeg_only(world, content_type):
    response = post(world, jpeg(), content_type)
    assert response.status_code == 415
    assert "image/jpeg" in response.json()["error"]
    assert CameraFrame.objects.count() == 0


def test_another_farm_cannot_see_the_frame(world):
    post(world, jpeg())
    response = world.client(world.outsider).get(f"/api/v1/vehicles/{world.tractor.id}/camera/")
    assert response.status_code == 404


def test_it_needs_a_key(world):
    response = world.client().post(URL, jpeg(), content_type="image/jpeg")
    assert response.status_code == 401
