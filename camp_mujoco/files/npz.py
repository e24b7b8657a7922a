"""Check an .npz archive before numpy reads it: sizes and dtypes from the headers alone.

``np.load`` allocates what an ``.npy`` header claims, so a tampered header (a (10**12,)
float64 array in a 1 kB file) ends in MemoryError rather than a readable error. `npz_problem`
reads only the zip directory and each member's header and compares the claimed array size
with the member's stored size and with a cap on the whole archive.
"""

from __future__ import annotations

import math
import os
import zipfile

import numpy as np

__all__ = ["npz_problem", "MAX_NPZ_BYTES"]

#: Largest uncompressed archive the loaders accept [bytes] (a 1000 x 1000 map with 8 cells
#: is about 70 MB; a checkpoint with a 10^6-entry replay buffer about 100 MB).
MAX_NPZ_BYTES = 2 * 2**30


def npz_problem(path: str | os.PathLike, max_bytes: int = MAX_NPZ_BYTES) -> str | None:
    """Why the .npz at ``path`` must not be loaded, or None: not a zip archive, more than
    ``max_bytes`` uncompressed, a member that is not a readable ``.npy`` header, an object
    dtype (needs pickle), or a header claiming more data than the member holds."""
    try:
        with zipfile.ZipFile(path) as archive:
            infos = archive.infolist()
            total = sum(info.file_size for info in infos)
            if total > max_bytes:
                return f"{total} bytes uncompressed, more than the {max_bytes} accepted"
            for info in infos:
                with archive.open(info) as member:
                    problem = _member_problem(member, info)
                if problem:
                    name = info.filename[:-4] if info.filename.endswith(".npy") else info.filename
                    return f"entry {name!r}: {problem}"
    except (zipfile.BadZipFile, OSError, EOFError, ValueError, NotImplementedError) as exc:
        return f"not an .npz archive ({type(exc).__name__}: {exc})"
    return None


def _member_problem(member, info: zipfile.ZipInfo) -> str | None:
    try:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(member)
        else:
            shape, _, dtype = np.lib.format.read_array_header_2_0(member)
    except (ValueError, OSError, EOFError, SyntaxError, TypeError) as exc:
        return f"not an .npy array ({exc})"
    if dtype.hasobject:
        return "object array (needs pickle, refused)"
    claimed = math.prod(int(n) for n in shape) * dtype.itemsize
    if claimed > info.file_size:
        return (f"header claims {claimed} bytes of data ({dtype} {tuple(shape)}), the entry "
                f"holds {info.file_size}")
    return None
