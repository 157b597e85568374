"""PLY meshes and point clouds through ``plyfile``, with guards for hostile files.

``read_ply(path)`` returns ``{element: {property: array}}``: a scalar property
is an ``(n,)`` array of its declared type (native byte order), a list property
an ``(n, k)`` array of its item type, ``k`` being the common list length
(lists of mixed lengths, e.g. triangles and quads in one face element, are
refused).

plyfile allocates an element's records from the count in the header, so
before it reads anything :func:`read_ply` checks every element's count against
the bytes the file holds (:func:`check_element_counts`): a header that claims
2e9 vertices over a 1 kB body is refused at once with a one-line error, not
answered with an allocation of gigabytes.  Binary list lengths are taken from
each element's first record and passed to plyfile as ``known_list_len``, so
that every binary element is memory-mapped in one piece (plyfile checks each
record's length against it) instead of being read record by record.

``write_ply(path, elements, faces=None, binary=True)`` writes the elements in
dict order (binary little-endian or ASCII); a 2-D array is a list property
with a ``uchar`` length.  The file is written atomically.
"""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import BinaryIO

import numpy as np
import plyfile

from ..errors import input_error
from . import atomic_path

MAX_HEADER_BYTES = 1 << 20
"""A header longer than this is refused (a PLY header is a few hundred bytes)."""
ASCII_VALUE_MIN_BYTES = 2
"""Fewest bytes of one ASCII value: a digit and a separator."""


def _header_bytes(path: Path, head: bytes) -> bytes:
    """The header in ``head`` (the file's first bytes), up to and including the ``end_header`` line."""
    if not head.startswith(b"ply"):
        raise input_error(path, "not a PLY file (no 'ply' magic)")
    for marker in (b"end_header\r\n", b"end_header\n", b"end_header\r"):
        end = head.find(marker)
        if end >= 0:
            return head[: end + len(marker)]
    raise input_error(path, "corrupt PLY header (no end_header line)")


def _parse_header(path: Path, header: bytes) -> plyfile.PlyData:
    """The header as a ``PlyData`` without element data.

    plyfile's own header parser (``PlyData._parse_header``): its public ``read``
    would allocate every element from the header's counts before any check.
    """
    try:
        return plyfile.PlyData._parse_header(io.BytesIO(header))
    except plyfile.PlyParseError as err:
        raise input_error(path, f"corrupt PLY header ({err})") from None
    except UnicodeDecodeError:
        raise input_error(path, "corrupt PLY header (not ASCII text)") from None


def _min_record_bytes(element: plyfile.PlyElement, text: bool) -> int:
    """The fewest bytes one record of ``element`` can take (its lists counted as empty)."""
    if text:
        return max(1, ASCII_VALUE_MIN_BYTES * len(element.properties))
    size = 0
    for prop in element.properties:
        is_list = isinstance(prop, plyfile.PlyListProperty)
        size += np.dtype(prop.len_dtype if is_list else prop.val_dtype).itemsize
    return max(1, size)


def check_element_counts(path: Path, header: plyfile.PlyData, body_bytes: int) -> None:
    """Refuse a header whose element counts need more bytes than the body holds."""
    need = 0
    for element in header.elements:
        if element.count < 0:
            raise input_error(path, f"corrupt PLY header (element '{element.name}' has a negative count)")
        need += element.count * _min_record_bytes(element, header.text)
        if need > body_bytes:
            raise input_error(
                path,
                f"truncated PLY file (the header declares {element.count} '{element.name}' records, "
                f"at least {need} bytes, but the body has {body_bytes})",
            )


def _known_list_lengths(
    path: Path, header: plyfile.PlyData, fh: BinaryIO, start: int, size: int
) -> tuple[dict, int]:
    """``{element: {list property: length}}`` read from each binary element's first record, and the byte
    offset where the data ends if every list has that length."""
    order = header.byte_order
    known: dict[str, dict[str, int]] = {}
    offset = start
    for element in header.elements:
        lengths: dict[str, int] = {}
        probe = offset
        for prop in element.properties:
            if not isinstance(prop, plyfile.PlyListProperty):
                probe += np.dtype(prop.val_dtype).itemsize
                continue
            count_type = np.dtype(prop.len_dtype).newbyteorder(order)
            if count_type.kind == "f":
                raise input_error(path, f"corrupt PLY header (list '{prop.name}' has a float length type)")
            k = 0
            if element.count:
                fh.seek(probe)
                raw = fh.read(count_type.itemsize)
                if len(raw) < count_type.itemsize:
                    raise input_error(path, f"truncated PLY file (element '{element.name}')")
                k = int(np.frombuffer(raw, count_type)[0])
                if k < 0:
                    raise input_error(path, f"corrupt PLY file (negative list length in '{element.name}')")
            lengths[prop.name] = k
            probe += count_type.itemsize + k * np.dtype(prop.val_dtype).itemsize
        if lengths:
            known[element.name] = lengths
        need = (probe - offset) * element.count
        if offset + need > size:
            raise input_error(
                path,
                f"truncated PLY file (element '{element.name}' needs {need} bytes, {size - offset} left)",
            )
        offset += need
    return known, offset


def _list_array(path: Path, element: str, prop: plyfile.PlyListProperty, column: np.ndarray) -> np.ndarray:
    """A list property as an (n, k) array: a mapped (n, k) column, or an object column of lists."""
    dtype = np.dtype(prop.val_dtype)
    if column.dtype != object:  # memory-mapped with a known length: already (n, k)
        return np.array(column, dtype=dtype)
    lengths = {len(v) for v in column}
    if len(lengths) > 1:
        raise input_error(
            path, f"PLY element '{element}' has lists of mixed lengths in '{prop.name}' (not supported)"
        )
    k = lengths.pop() if lengths else 0
    if not len(column):
        return np.zeros((0, k), dtype)
    return np.stack([np.asarray(v, dtype=dtype) for v in column]).reshape(len(column), k)


def _arrays(path: Path, ply: plyfile.PlyData) -> dict[str, dict[str, np.ndarray]]:
    """Copies of every element's columns, native byte order (no view of the mapped file survives)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for element in ply.elements:
        arrays: dict[str, np.ndarray] = {}
        for prop in element.properties:
            column = element.data[prop.name]
            if isinstance(prop, plyfile.PlyListProperty):
                arrays[prop.name] = _list_array(path, element.name, prop, column)
            else:
                arrays[prop.name] = np.array(column, dtype=np.dtype(prop.val_dtype))
        out[element.name] = arrays
    return out


def _check_names(path: Path, header: plyfile.PlyData) -> None:
    names = [e.name for e in header.elements]
    if len(set(names)) != len(names):
        raise input_error(path, "PLY header declares an element twice")
    for element in header.elements:
        props = [p.name for p in element.properties]
        if len(set(props)) != len(props):
            raise input_error(path, f"PLY element '{element.name}' declares a property twice")


def read_ply(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Read every element of a PLY file: ``{element: {property: array}}``."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            size = os.fstat(fh.fileno()).st_size
            header_bytes = _header_bytes(path, fh.read(MAX_HEADER_BYTES))
            header = _parse_header(path, header_bytes)
            _check_names(path, header)
            check_element_counts(path, header, size - len(header_bytes))
            known, end = (
                ({}, size) if header.text else _known_list_lengths(path, header, fh, len(header_bytes), size)
            )
            fh.seek(0)
            try:
                ply = plyfile.PlyData.read(fh, mmap="c", known_list_len=known)
            except plyfile.PlyElementParseError as err:
                if err.message == "unexpected list length":
                    raise input_error(
                        path,
                        f"PLY element '{err.element.name}' has lists of mixed lengths in "
                        f"'{err.prop.name}' (not supported)",
                    ) from None
                raise input_error(path, f"corrupt PLY file ({err})") from None
            except (plyfile.PlyParseError, ValueError, OverflowError, TypeError, IndexError) as err:
                msg = str(err).splitlines()[0] if str(err) else type(err).__name__
                raise input_error(path, f"corrupt PLY file ({msg})") from None
            if end < size:
                raise input_error(
                    path,
                    f"corrupt PLY file (the body holds {size - end} bytes more than the header's element "
                    "counts declare: a wrong vertex or face count?)",
                )
            return _arrays(path, ply)
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except IsADirectoryError:
        raise input_error(path, "is a folder, expected a PLY file") from None
    except OSError as err:
        raise input_error(path, f"cannot read ({err.strerror})") from None


def _element(name: str, props: dict[str, np.ndarray]) -> plyfile.PlyElement:
    """One element from same-length columns; a 2-D column is a list property with a ``uchar`` length."""
    arrays = {k: np.asarray(v) for k, v in props.items()}
    lengths = {a.shape[0] for a in arrays.values()}
    if len(lengths) > 1:
        raise ValueError(f"element {name!r}: properties have different lengths {sorted(lengths)}")
    n = lengths.pop() if lengths else 0
    fields: list[tuple] = []
    for pname, arr in arrays.items():
        if arr.dtype.kind not in "iuf" or arr.dtype.itemsize > 8 or arr.dtype == np.float16:
            raise TypeError(f"{name}.{pname}: dtype {arr.dtype} has no PLY type")
        code = "<" + arr.dtype.kind + str(arr.dtype.itemsize)
        if arr.ndim == 1:
            fields.append((pname, code))
        elif arr.ndim == 2:
            if arr.shape[1] > 255:
                raise ValueError(f"{name}.{pname}: lists longer than 255 are not supported")
            fields.append((pname, code, (arr.shape[1],)))
        else:
            raise ValueError(f"{name}.{pname}: expected a 1-D or 2-D array, got shape {arr.shape}")
    records = np.zeros(n, dtype=np.dtype(fields))
    for pname, arr in arrays.items():
        records[pname] = arr
    return plyfile.PlyElement.describe(records, name, len_types={p: "u1" for p in arrays})


def ply_bytes(
    elements: dict[str, dict[str, np.ndarray]],
    faces: np.ndarray | None = None,
    binary: bool = True,
    comments: tuple[str, ...] = (),
) -> bytes:
    """The PLY file of ``elements`` (and optional ``faces`` (F, k)) as bytes."""
    elems = {name: dict(props) for name, props in elements.items()}
    if faces is not None:
        if "face" in elems:
            raise ValueError("give faces either in elements['face'] or as faces, not both")
        f = np.asarray(faces)
        if f.ndim != 2:
            raise ValueError(f"faces must be (F, k), got shape {f.shape}")
        elems["face"] = {"vertex_indices": f.astype(np.int32)}
    ply = plyfile.PlyData(
        [_element(name, props) for name, props in elems.items()],
        text=not binary,
        byte_order="<",
        comments=list(comments),
    )
    buf = io.BytesIO()
    ply.write(buf)
    return buf.getvalue()


def write_ply(
    path: str | Path,
    elements: dict[str, dict[str, np.ndarray]],
    faces: np.ndarray | None = None,
    binary: bool = True,
    comments: tuple[str, ...] = (),
) -> None:
    """Write ``elements`` (and optional ``faces`` (F, k)) as a PLY file, atomically.

    Arrays keep their dtype (float32 -> ``float``, uint8 -> ``uchar`` ...);
    2-D arrays become list properties with a ``uchar`` length.  ``binary``
    selects binary little-endian, else ASCII.
    """
    data = ply_bytes(elements, faces, binary, comments)
    with atomic_path(path) as tmp:
        tmp.write_bytes(data)
