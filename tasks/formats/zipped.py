"""Zip files (KMZ, zipped shapefiles, zipped TASKDATA) opened with ceilings.

A few kilobytes of zip can unpack to gigabytes (a zip bomb), and a zip can
be damaged or use what Python cannot unpack (encryption, AES's method 99).
Every member is refused by the size its header declares and again while it
is read, whatever the header said; each member may unpack to at most what
an upload may be, and all members read together to a few times that.
"""

import io
import zipfile
import zlib

from django.utils.translation import gettext as _

from .problems import FileProblem, megabytes, whole
from .validate import Limits

# A shapefile is read as three or four members; nothing needs more than this.
MEMBERS_READ_PER_UPLOAD = 4
MAX_MEMBERS = 10_000
_READ_BLOCK = 1024 * 1024


class Archive:
    """A zip file and how much of it has been unpacked so far."""

    def __init__(self, data: bytes, limits: Limits) -> None:
        try:
            self.zip = zipfile.ZipFile(io.BytesIO(data))
            infos = self.zip.infolist()
        except (zipfile.BadZipFile, zipfile.LargeZipFile, ValueError, EOFError, OSError):
            raise FileProblem(_("the zip file is damaged and cannot be opened")) from None
        if len(infos) > MAX_MEMBERS:
            raise FileProblem(
                _("the zip file holds %(count)s files; the limit is %(limit)s")
                % {"count": whole(len(infos)), "limit": whole(MAX_MEMBERS)}
            )
        self.limits = limits
        self.unpacked = 0

    def names(self) -> list[str]:
        return [i.filename for i in self.zip.infolist() if not i.is_dir()]

    def read(self, name: str) -> bytes:
        limit = self.limits.max_member_bytes
        budget = limit * MEMBERS_READ_PER_UPLOAD - self.unpacked
        info = self.zip.getinfo(name)
        if info.flag_bits & 0x1:
            raise FileProblem(
                _("'%(name)s' in the zip file is encrypted; unpack it and upload that")
                % {"name": name}
            )
        if info.file_size > min(limit, budget):
            raise FileProblem(_too_big(name, limit))
        data = self._read(info, min(limit, budget))
        self.unpacked += len(data)
        return data

    def _read(self, info: zipfile.ZipInfo, limit: int) -> bytes:
        # The declared size can lie: read in blocks and stop one byte past the limit.
        out = bytearray()
        try:
            with self.zip.open(info) as member:
                while len(out) <= limit:
                    block = member.read(_READ_BLOCK)
                    if not block:
                        break
                    out += block
        except NotImplementedError:
            raise FileProblem(
                _(
                    "'%(name)s' in the zip file is packed with a method that cannot be "
                    "unpacked here (method %(method)s); zip it again with deflate"
                )
                % {"name": info.filename, "method": info.compress_type}
            ) from None
        except RuntimeError as problem:  # zipfile's "File ... is encrypted, password required"
            raise FileProblem(
                _("'%(name)s' in the zip file cannot be read (%(reason)s)")
                % {"name": info.filename, "reason": problem}
            ) from None
        except (zipfile.BadZipFile, zlib.error, EOFError, OSError, ValueError) as problem:
            raise FileProblem(
                _("'%(name)s' in the zip file is damaged (%(reason)s)")
                % {"name": info.filename, "reason": f"{type(problem).__name__}: {problem}"}
            ) from None
        if len(out) > limit:
            raise FileProblem(_too_big(info.filename, limit))
        return bytes(out)


def _too_big(name: str, limit: int) -> str:
    return _(
        "'%(name)s' in the zip file unpacks to more than %(limit)s MB, the most one upload may hold"
    ) % {"name": name, "limit": megabytes(limit)}


def open_zip(data: bytes, limits: Limits | None = None) -> Archive:
    return Archive(data, limits or Limits())
