"""Zip files (KMZ, zipped shapefiles, zipped TASKDATA) opened with a ceiling.

A few kilobytes of zip can unpack to gigabytes (a zip bomb); every member is
read with a limit, whatever size its header claims.
"""

import io
import zipfile

from .problems import FileProblem

MAX_UNZIPPED_BYTES = 64 * 1024 * 1024


def open_zip(data: bytes) -> zipfile.ZipFile:
    try:
        return zipfile.ZipFile(io.BytesIO(data))
    except zipfile.BadZipFile:
        raise FileProblem("the zip file is damaged and cannot be opened") from None


def read_member(archive: zipfile.ZipFile, name: str) -> bytes:
    limit = MAX_UNZIPPED_BYTES
    if archive.getinfo(name).file_size > limit:
        raise FileProblem(f"'{name}' in the zip file unpacks to more than {limit:,} bytes")
    with archive.open(name) as member:
        data = member.read(limit + 1)
    if len(data) > limit:
        raise FileProblem(f"'{name}' in the zip file unpacks to more than {limit:,} bytes")
    return data
