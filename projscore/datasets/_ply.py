"""A small, fast numpy reader and writer for PLY files.

Supports the three PLY formats (``ascii``, ``binary_little_endian``,
``binary_big_endian``), any number of elements with typed scalar properties,
and list properties whose length is the same in every record of an element
(triangle or quad faces).  Elements are read with one ``np.frombuffer`` per
element (binary) or one token split (ASCII), never with a per-record Python
loop.  Every problem with a file (truncated, corrupt header, unknown type,
mixed polygon sizes) is an :class:`~projscore.errors.InputError` naming the
file.

``read_ply(path)`` returns ``{element: {property: array}}``: a scalar property
is an ``(n,)`` array of its declared type, a list property an ``(n, k)`` array
of its item type (``k`` = the common list length).

``write_ply(path, elements, faces=None, binary=True)`` writes the elements in
dict order; a 2-D array is written as a list property with a ``uchar`` count.
``faces`` (F, k) is a shorthand for ``elements["face"] = {"vertex_indices": faces}``.
The file is written atomically (temporary name, then rename).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, input_error
from ..io import atomic_path

_TYPES: dict[str, str] = {
    "char": "i1",
    "int8": "i1",
    "uchar": "u1",
    "uint8": "u1",
    "short": "i2",
    "int16": "i2",
    "ushort": "u2",
    "uint16": "u2",
    "int": "i4",
    "int32": "i4",
    "uint": "u4",
    "uint32": "u4",
    "float": "f4",
    "float32": "f4",
    "double": "f8",
    "float64": "f8",
}
_NAME_OF: dict[str, str] = {
    "i1": "char",
    "u1": "uchar",
    "i2": "short",
    "u2": "ushort",
    "i4": "int",
    "u4": "uint",
    "f4": "float",
    "f8": "double",
}
_MAX_HEADER_BYTES = 1 << 20


@dataclass
class _Prop:
    name: str
    code: str
    """numpy type code without byte order, e.g. ``f4``."""
    count_code: str | None = None
    """Type code of the list length for a list property, else None."""


@dataclass
class _Element:
    name: str
    count: int
    props: list[_Prop]


def _parse_header(path: Path, data: bytes) -> tuple[str, list[_Element], int]:
    """(format, elements, byte offset of the body)."""
    if not data.startswith(b"ply"):
        raise input_error(path, "not a PLY file (no 'ply' magic)")
    end = -1
    for marker in (b"end_header\n", b"end_header\r\n"):
        end = data.find(marker, 0, _MAX_HEADER_BYTES)
        if end >= 0:
            body_start = end + len(marker)
            break
    if end < 0:
        raise input_error(path, "corrupt PLY header (no end_header line)")
    try:
        lines = data[:end].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise input_error(path, "corrupt PLY header (not ASCII text)") from None
    fmt = ""
    elements: list[_Element] = []
    for lineno, raw in enumerate(lines[1:], start=2):
        words = raw.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        key = words[0]
        bad = input_error(path, f"corrupt PLY header line {lineno}: {raw.strip()!r}")
        if key == "format":
            if len(words) < 2 or words[1] not in ("ascii", "binary_little_endian", "binary_big_endian"):
                raise bad
            fmt = words[1]
        elif key == "element":
            if len(words) != 3 or not words[2].isdigit():
                raise bad
            elements.append(_Element(words[1], int(words[2]), []))
        elif key == "property":
            if not elements:
                raise bad
            if len(words) == 5 and words[1] == "list":
                if words[2] not in _TYPES or words[3] not in _TYPES:
                    raise input_error(path, f"unknown PLY type in header line {lineno}: {raw.strip()!r}")
                count_code = _TYPES[words[2]]
                if count_code[0] == "f":
                    raise bad
                elements[-1].props.append(_Prop(words[4], _TYPES[words[3]], count_code))
            elif len(words) == 3:
                if words[1] not in _TYPES:
                    raise input_error(path, f"unknown PLY type in header line {lineno}: {raw.strip()!r}")
                elements[-1].props.append(_Prop(words[2], _TYPES[words[1]]))
            else:
                raise bad
        else:
            raise bad
    if not fmt:
        raise input_error(path, "corrupt PLY header (no format line)")
    for el in elements:
        names = [p.name for p in el.props]
        if len(set(names)) != len(names):
            raise input_error(path, f"PLY element '{el.name}' declares a property twice")
    return fmt, elements, body_start


def _read_binary_element(path: Path, buf: memoryview, pos: int, el: _Element, order: str) -> tuple[dict, int]:
    """Decode one element starting at byte ``pos``; return its arrays and the end position."""
    # Build one structured dtype for a record.  List lengths are assumed equal to
    # the first record's; that assumption is checked afterwards on every record.
    fields: list[tuple[str, str]] = []
    probe = pos
    list_len: dict[str, int] = {}
    for i, p in enumerate(el.props):
        if p.count_code is None:
            fields.append((f"p{i}", order + p.code))
            probe += np.dtype(p.code).itemsize
            continue
        csize = np.dtype(p.count_code).itemsize
        if el.count == 0:
            k = 0
        else:
            if probe + csize > len(buf):
                raise input_error(path, f"truncated PLY file (element '{el.name}')")
            k = int(np.frombuffer(buf, order + p.count_code, 1, probe)[0])
            if k < 0:
                raise input_error(path, f"corrupt PLY file (negative list length in '{el.name}')")
            if probe + csize + k * np.dtype(p.code).itemsize > len(buf):
                raise input_error(
                    path, f"truncated PLY file (a list of element '{el.name}' runs past the end)"
                )
        list_len[p.name] = k
        fields.append((f"c{i}", order + p.count_code))
        if k:
            fields.append((f"p{i}", order + p.code, (k,)))  # type: ignore[arg-type]
        probe += csize + k * np.dtype(p.code).itemsize
    dtype = np.dtype(fields)
    need = dtype.itemsize * el.count
    if pos + need > len(buf):
        raise input_error(
            path,
            f"truncated PLY file (element '{el.name}' needs {need} bytes, {len(buf) - pos} left)",
        )
    rec = np.frombuffer(buf, dtype, el.count, pos)
    out: dict[str, np.ndarray] = {}
    for i, p in enumerate(el.props):
        if p.count_code is None:
            out[p.name] = rec[f"p{i}"].astype(p.code)
            continue
        k = list_len[p.name]
        if el.count and not np.all(rec[f"c{i}"] == k):
            raise input_error(
                path, f"PLY element '{el.name}' has lists of mixed lengths in '{p.name}' (not supported)"
            )
        out[p.name] = rec[f"p{i}"].astype(p.code) if k else np.zeros((el.count, 0), p.code)
    return out, pos + need


def _read_ascii(path: Path, body: bytes, elements: list[_Element]) -> dict[str, dict[str, np.ndarray]]:
    try:
        tokens = body.split()
    except MemoryError:  # pragma: no cover - absurd files
        raise input_error(path, "PLY body too large") from None
    pos = 0
    out: dict[str, dict[str, np.ndarray]] = {}
    for el in elements:
        # Record width in tokens, from the first record's list lengths (checked below).
        width = 0
        list_len: dict[str, int] = {}
        for p in el.props:
            if p.count_code is None:
                width += 1
                continue
            if el.count == 0:
                k = 0
            else:
                if pos + width >= len(tokens):
                    raise input_error(path, f"truncated PLY file (element '{el.name}')")
                try:
                    k = int(tokens[pos + width])
                except ValueError:
                    raise input_error(path, f"corrupt PLY list length in element '{el.name}'") from None
                if k < 0:
                    raise input_error(path, f"corrupt PLY file (negative list length in '{el.name}')")
            list_len[p.name] = k
            width += 1 + k
        n_tok = width * el.count
        if pos + n_tok > len(tokens):
            raise input_error(path, f"truncated PLY file (element '{el.name}')")
        chunk = tokens[pos : pos + n_tok]
        pos += n_tok
        try:
            table = np.array(chunk, dtype=np.float64).reshape(el.count, width)
        except ValueError:
            raise input_error(
                path, f"corrupt PLY file (a value of element '{el.name}' is not a number)"
            ) from None
        arrays: dict[str, np.ndarray] = {}
        col = 0
        for p in el.props:
            if p.count_code is None:
                arrays[p.name] = _cast(path, table[:, col], p.code, el.name)
                col += 1
                continue
            k = list_len[p.name]
            if el.count and not np.all(table[:, col] == k):
                raise input_error(
                    path, f"PLY element '{el.name}' has lists of mixed lengths in '{p.name}' (not supported)"
                )
            arrays[p.name] = _cast(path, table[:, col + 1 : col + 1 + k], p.code, el.name)
            col += 1 + k
        out[el.name] = arrays
    return out


def _cast(path: Path, values: np.ndarray, code: str, element: str) -> np.ndarray:
    dt = np.dtype(code)
    if dt.kind in "iu":
        info = np.iinfo(dt)
        if values.size and (
            not np.all(np.isfinite(values))
            or values.min() < info.min
            or values.max() > info.max
            or not np.all(values == np.round(values))
        ):
            raise input_error(
                path, f"corrupt PLY file (value out of range for {_NAME_OF[code]} in '{element}')"
            )
    return values.astype(dt)


def read_ply(path: str | Path) -> dict[str, dict[str, np.ndarray]]:
    """Read every element of a PLY file: ``{element: {property: array}}``."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise input_error(path, "file not found") from None
    except IsADirectoryError:
        raise input_error(path, "is a folder, expected a PLY file") from None
    except OSError as err:
        raise input_error(path, f"cannot read ({err.strerror})") from None
    fmt, elements, body_start = _parse_header(path, data)
    if fmt == "ascii":
        return _read_ascii(path, data[body_start:], elements)
    order = "<" if fmt == "binary_little_endian" else ">"
    buf = memoryview(data)
    pos = body_start
    out: dict[str, dict[str, np.ndarray]] = {}
    for el in elements:
        out[el.name], pos = _read_binary_element(path, buf, pos, el, order)
    return out


def _ply_type(arr: np.ndarray, where: str) -> str:
    code = arr.dtype.kind + str(arr.dtype.itemsize)
    if code not in _NAME_OF:
        raise TypeError(f"{where}: dtype {arr.dtype} has no PLY type")
    return code


def _ascii_format(code: str) -> str:
    if code == "f4":
        return "%.9g"
    if code == "f8":
        return "%.17g"
    return "%d"


def write_ply(
    path: str | Path,
    elements: dict[str, dict[str, np.ndarray]],
    faces: np.ndarray | None = None,
    binary: bool = True,
    comments: tuple[str, ...] = (),
) -> None:
    """Write ``elements`` (and optional ``faces``) as a PLY file, atomically.

    Arrays keep their dtype (float32 -> ``float``, uint8 -> ``uchar`` ...);
    2-D arrays become list properties with a ``uchar`` length.  ``binary``
    selects binary little-endian, else ASCII.
    """
    elems = {name: dict(props) for name, props in elements.items()}
    if faces is not None:
        if "face" in elems:
            raise ValueError("give faces either in elements['face'] or as faces, not both")
        f = np.asarray(faces)
        if f.ndim != 2:
            raise ValueError(f"faces must be (F, k), got shape {f.shape}")
        elems["face"] = {"vertex_indices": f.astype(np.int32)}
    header = ["ply", f"format {'binary_little_endian' if binary else 'ascii'} 1.0"]
    header += [f"comment {c}" for c in comments]
    bodies: list[bytes] = []
    for name, props in elems.items():
        arrays = {k: np.asarray(v) for k, v in props.items()}
        lengths = {a.shape[0] for a in arrays.values()}
        if len(lengths) > 1:
            raise ValueError(f"element {name!r}: properties have different lengths {sorted(lengths)}")
        n = lengths.pop() if lengths else 0
        header.append(f"element {name} {n}")
        fields: list[tuple] = []
        columns: list[tuple[np.ndarray, str]] = []
        for pname, arr in arrays.items():
            code = _ply_type(arr, f"{name}.{pname}")
            if arr.ndim == 1:
                header.append(f"property {_NAME_OF[code]} {pname}")
                fields.append((pname, "<" + code))
                columns.append((arr, code))
            elif arr.ndim == 2:
                k = arr.shape[1]
                if k > 255:
                    raise ValueError(f"{name}.{pname}: lists longer than 255 are not supported")
                header.append(f"property list uchar {_NAME_OF[code]} {pname}")
                fields.append((f"{pname}__n", "u1"))
                fields.append((pname, "<" + code, (k,)))
                columns.append((np.full(n, k, np.uint8), "u1"))
                columns.extend((arr[:, j], code) for j in range(k))
            else:
                raise ValueError(f"{name}.{pname}: expected a 1-D or 2-D array, got shape {arr.shape}")
        if binary:
            rec = np.zeros(n, dtype=np.dtype(fields))
            for pname, arr in arrays.items():
                rec[pname] = arr
                if arr.ndim == 2:
                    rec[f"{pname}__n"] = arr.shape[1]
            bodies.append(rec.tobytes())
        elif n:
            cols = [np.char.mod(_ascii_format(code), col) for col, code in columns]
            lines = cols[0]
            for c in cols[1:]:
                lines = np.char.add(np.char.add(lines, " "), c)
            bodies.append(("\n".join(lines.tolist()) + "\n").encode("ascii"))
    header.append("end_header")
    payload = ("\n".join(header) + "\n").encode("ascii") + b"".join(bodies)
    with atomic_path(path) as tmp:
        tmp.write_bytes(payload)


__all__ = ["InputError", "read_ply", "write_ply"]
