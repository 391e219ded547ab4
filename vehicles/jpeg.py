"""Is a camera frame a whole JPEG of a sensible size? Pillow reads its header, then
decodes it at an eighth of its size (libjpeg's DCT scaling: the whole entropy-coded
stream is read, so a cut or corrupt frame is found, at a fraction of the cost)."""

import io
import warnings

from PIL import Image

MAX_SIDE_PX = 4096


def jpeg_problem(data: bytes) -> str | None:
    """What is wrong with `data` as a camera frame, or None for a whole JPEG."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(io.BytesIO(data), formats=["JPEG"]) as image:
                width, height = image.size
                if not (0 < width <= MAX_SIDE_PX and 0 < height <= MAX_SIDE_PX):
                    return _too_large(width, height)
                image.draft("RGB", (max(1, width // 8), max(1, height // 8)))
                image.load()
    except (Image.DecompressionBombError, Image.DecompressionBombWarning):
        return _too_large(None, None)
    except (OSError, SyntaxError, ValueError, EOFError) as problem:
        # UnidentifiedImageError is an OSError; a cut stream ends in OSError too.
        return f"the body must be a whole JPEG image ({problem})"
    return None


def _too_large(width: int | None, height: int | None) -> str:
    size = f"{width} x {height} pixels" if width is not None else "too many pixels"
    return f"the JPEG must be at most {MAX_SIDE_PX} x {MAX_SIDE_PX} pixels, not {size}"
