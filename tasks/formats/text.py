"""Bytes to text for the text formats: UTF-8 with or without a BOM, else Latin-1."""


def decode(data: bytes) -> str:
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError:
        # Old Windows tools write cp1252/Latin-1; coordinates are ASCII anyway.
        return data.decode("latin-1")
