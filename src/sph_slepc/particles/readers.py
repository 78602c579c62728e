"""Particle sets read from files (plain NumPy/h5py/meshio, no MPI): every rank reads the whole
file and serves its index range.

Formats (``format: auto`` finds it from the file's first bytes and name):

* **PySPH HDF5** (``.hdf5``, ``.h5``: an HDF5 file with a group ``particles/<array>/arrays``), as
  ``pysph.solver.utils.dump`` writes it: one dataset per property (``x``, ``y``, ``z``, ``m``,
  ``rho``, ``h``, ...; a property whose attribute ``stored`` is false is an empty placeholder),
  ``solver_data`` attributes ``t``, ``dt``, ``count``.
* **PySPH npz** (``.npz`` with a ``version`` entry): version 2 holds, pickled, ``particles`` =
  ``{array: {"arrays": {prop: data}, "properties": ..., "constants": ...}}`` and
  ``solver_data``; version 1 ``arrays`` = ``{array: {prop: data}}``.  Being pickles, they are
  loaded with ``allow_pickle``: read only files you trust (as PySPH's own ``load`` does).
* **CSV** (``.csv``): a header line naming the columns, then one row per particle; the separator
  is found from the header (``,``, ``;``, tab or blanks); lines starting with ``#`` are skipped,
  and so are the lines above the header (the first line naming an x column: DualSPHysics'
  PartCSV writes its time and count there).
  Positions are the columns ``x``, ``y``, ``z`` (also ``Pos.x``, ``Points:0``, …, case and units
  in brackets ignored); every other numeric column is a field.
* **anything meshio reads** (``.vtu``, ``.vtk``, ``.xdmf``, ...): the points, point-data arrays
  as fields.
* **legacy VTK POLYDATA** (``.vtk`` with ``DATASET POLYDATA``, ASCII or BINARY, as DualSPHysics'
  PartVTK writes its particles; meshio does not read POLYDATA): ``POINTS`` and the
  ``POINT_DATA`` arrays (``SCALARS``, ``VECTORS``, ``FIELD``), the cells skipped.
* **VTK XML PolyData** (``.vtp``, as SPHinXsys writes its particles; meshio does not read it):
  the Points and the scalar PointData arrays, ascii or inline uncompressed base64 binary.

Every reader keeps the coordinates x, y, z the file has (N × 3; one it lacks is 0: a PySPH array
without z, a CSV without a z column, a 2-D mesh), and ``select_axes`` takes the set's ``dim`` of
them (``axes``: ``auto``, the first ``dim`` that vary, e.g. x, z of a 2-D DualSPHysics run in the
x–z plane; or names given), for the fluid and its wall particles alike (``take_axes``); a set
flat in a coordinate taken (every particle at one y, with ``dim: 3``) is refused.

With ``array`` the PySPH particle array is chosen (default: the only one, else ``fluid``).  Of a
PySPH array only the real particles are taken (``tag`` 0): remote and ghost copies (tags 1, 2,
in a file dumped with ``only_real=False``) are left out, and counted in ``summary``.

Volumes (``volumes``): ``uniform`` (V = δr^d), ``m/rho`` (V_b = m_b/ρ_b, the mass field ``m`` or
``mass`` over the density field ``rho``, ``rhop`` or ``density``), ``A/B`` (the field A over the
field B), or the name of a field holding the volumes.  Field names match exactly, else ignoring
case and units in brackets (``Mass [kg]`` is ``mass``).

Checks, each a one-line ``ParticleFileError``: no positions, NaN/inf coordinates, coincident
particles (exactly equal positions, after wrapping), a missing volume field or one with
non-finite, zero or negative values.  In a periodic box (origin 0, sides ``box``) particles
outside [0, L) are wrapped into it by default and counted (``n_wrapped``, in ``summary``), or,
with ``outside_box: error``, refused.  Wrapping changes nothing in a periodic set, so a code's
periodic domain [a, a + L) need not start at 0.

The global order is the file's particles sorted along a Morton curve, so that a rank's index
range is a compact region; ``source_index[i]`` is the file's index of particle i.

Walls (``walls``, a ``file_walls.FileWalls``): the box is then not periodic (nothing is wrapped;
the fluid must lie inside it across its walled faces), and the wall particles of an extrapolated
model (another PySPH array, the particles a field flags, or a second file) are read with the
fluid and served whole, in their file's order, by ``wall_particles`` and ``wall_volumes``.
"""
from __future__ import annotations

import contextlib
import io
import os
import re
import zipfile
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from .base import (
    ParticleFileError,
    PointSet,
    coincident_pair,
    morton_order,
    outside_box,
    wrap_into_box,
)

FILE_FORMATS = ("auto", "pysph", "meshio", "csv")
OUTSIDE_BOX = ("wrap", "error")
MASS_FIELDS = ("m", "mass")
DENSITY_FIELDS = ("rho", "rhop", "density")
#: Fields naming each particle across a run's snapshots (matched as the volume fields are):
#: PySPH's ``gid``, DualSPHysics' ``Idp``, SPHinXsys' ``OriginalParticle_ID``; the first found.
IDENTITY_FIELDS = ("gid", "Idp", "OriginalParticle_ID")
AXES = ("x", "y", "z")
#: A coordinate is constant over a set when its spread is at most this times the set's extent.
CONSTANT_SPREAD = 1e-9
_HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"
_ZIP_MAGIC = b"PK\x03\x04"


@dataclass
class RawParticles:
    """What a reader found: the coordinates x, y, z (N × 3, those the file has not 0), named
    per-particle fields, and a description."""

    points: np.ndarray
    fields: dict
    format: str
    time: float | None = None
    array: str | None = None
    left_out: int = 0  # PySPH remote/ghost particles (tag ≠ 0) not taken
    rows: np.ndarray | None = None  # the file's row of each particle kept, when some were left out
    missing: tuple = ()  # the coordinates the file does not have (0 in points)


# -- the readers ------------------------------------------------------------------------------


def _three(points: np.ndarray) -> np.ndarray:
    """Points of 1, 2 or 3 coordinates as N × 3 (the ones missing 0, as a 2-D mesh means)."""
    out = np.zeros((len(points), 3))
    out[:, : min(points.shape[1], 3)] = points[:, :3]
    return out


def _text(value) -> str:
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def _choose_array(path: str, names: list, wanted: str | None) -> str:
    if not names:
        raise ParticleFileError(f"{path}: PySPH file without particle arrays")
    if wanted is not None:
        if wanted not in names:
            raise ParticleFileError(
                f"{path}: no particle array {wanted!r} (the file has {', '.join(sorted(names))})", key="array"
            )
        return wanted
    if len(names) == 1:
        return names[0]
    if "fluid" in names:
        return "fluid"
    raise ParticleFileError(
        f"{path}: several particle arrays ({', '.join(sorted(names))}) and none is 'fluid': choose one with particles.array",
        key="array",
    )


def _pysph_points(path: str, props: dict, fmt: str, time, array: str) -> RawParticles:
    """Coordinates x, y, z of a PySPH property dict (1-D numeric arrays of one length); a y or z
    not stored is 0 (as PySPH's default)."""
    props = {k: np.asarray(v) for k, v in props.items() if np.ndim(v) == 1 and len(v)}
    if "x" not in props:
        raise ParticleFileError(f"{path}: particle array {array!r} has no stored x (no positions)")
    names = [c for c in AXES if c in props]
    lengths = {len(props[c]) for c in names}
    if len(lengths) != 1:
        raise ParticleFileError(f"{path}: particle array {array!r}: coordinates of different lengths")
    n = lengths.pop()
    fields = {k: v.astype(float) for k, v in props.items() if len(v) == n and np.issubdtype(v.dtype, np.number)}
    left_out, rows = 0, None
    if "tag" in fields and np.any(fields["tag"] != 0):  # remote (1) and ghost (2) particles: copies
        real = fields["tag"] == 0
        left_out, rows = int((~real).sum()), np.nonzero(real)[0]
        fields = {k: v[real] for k, v in fields.items()}
    points = np.stack([fields[c] if c in names else np.zeros(len(fields["x"])) for c in AXES], axis=1)
    missing = tuple(c for c in AXES if c not in names)
    return RawParticles(points, fields, fmt, time, array, left_out, rows, missing)


def read_pysph_hdf5(path: str, array: str | None = None) -> RawParticles:
    """A PySPH ``.hdf5`` output file (``particles/<array>/arrays/<prop>``, ``solver_data``)."""
    import h5py

    try:
        with h5py.File(path, "r") as f:
            if "particles" not in f:
                raise ParticleFileError(f"{path}: an HDF5 file without a 'particles' group (not PySPH output)")
            group = f["particles"]
            name = _choose_array(path, [_text(k) for k in group.keys()], array)
            if "arrays" not in group[name]:
                raise ParticleFileError(f"{path}: particles/{name} has no 'arrays' group (not PySPH output)")
            props = {}
            for prop, dataset in group[name]["arrays"].items():
                stored = dataset.attrs.get("stored", True)
                if bool(stored) and dataset.ndim == 1:
                    props[_text(prop)] = dataset[()]
            time = None
            if "solver_data" in f and "t" in f["solver_data"].attrs:
                time = float(f["solver_data"].attrs["t"])
    except OSError as exc:
        raise ParticleFileError(f"{path}: cannot read it as HDF5 ({exc})") from None
    return _pysph_points(path, props, "PySPH HDF5", time, name)


def _unpickled(value):
    value = value.item() if isinstance(value, np.ndarray) and value.dtype == object else value
    if isinstance(value, dict):
        return {_text(k): _unpickled(v) for k, v in value.items()}
    return value


def read_pysph_npz(path: str, array: str | None = None) -> RawParticles:
    """A PySPH ``.npz`` output file, version 1 or 2 (pickled dictionaries: trusted files only)."""
    try:
        with np.load(path, allow_pickle=True, encoding="bytes") as data:
            if "version" not in data.files:
                raise ParticleFileError(f"{path}: an npz file without 'version' (not PySPH output)")
            version = int(data["version"])
            solver = _unpickled(data["solver_data"]) if "solver_data" in data.files else {}
            if version == 1:
                arrays = _unpickled(data["arrays"])
                per_array = {k: v for k, v in arrays.items()}
            elif version == 2:
                particles = _unpickled(data["particles"])
                per_array = {k: v.get("arrays", {}) for k, v in particles.items()}
            else:
                raise ParticleFileError(f"{path}: PySPH npz version {version} is not known (1 or 2)")
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        if isinstance(exc, ParticleFileError):
            raise
        raise ParticleFileError(f"{path}: cannot read it as npz ({exc})") from None
    name = _choose_array(path, list(per_array), array)
    time = solver.get("t") if isinstance(solver, dict) else None
    return _pysph_points(path, per_array[name], "PySPH npz", None if time is None else float(time), name)


_POSITION_NAMES = (
    ("x", "pos.x", "pos_x", "posx", "points:0", "points_0", "coords:0", "position:0", "position_x"),
    ("y", "pos.y", "pos_y", "posy", "points:1", "points_1", "coords:1", "position:1", "position_y"),
    ("z", "pos.z", "pos_z", "posz", "points:2", "points_2", "coords:2", "position:2", "position_z"),
)


def _column_key(name: str) -> str:
    """A header name without quotes, units in brackets, blanks and case."""
    name = name.strip().strip('"').strip("'")
    name = re.sub(r"\s*[\[(].*?[\])]\s*$", "", name)
    return name.strip().lower()


def _header_names(line: str) -> tuple[str | None, list, list]:
    """The separator, the names and their keys of a CSV header line."""
    sep = next((s for s in (";", ",", "\t") if s in line), None)
    names = line.split(sep) if sep else line.split()
    return sep, names, [_column_key(n) for n in names]


def read_csv(path: str) -> RawParticles:
    """A CSV file with a header line naming the columns: x needed, a y or z column missing is 0.
    The header is the first line naming an x column; the lines before it (a code's own head, as
    DualSPHysics' PartCSV writes the time and the count above its header) are skipped, and so
    is an empty column after a trailing separator."""
    try:
        with open(path, encoding="utf-8-sig") as fh:
            lines = fh.read().splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise ParticleFileError(f"{path}: cannot read it as text ({exc})") from None
    body = [(k, line) for k, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]
    if not body:
        raise ParticleFileError(f"{path}: an empty CSV file (no header, no positions)")
    first = next((i for i, (_, line) in enumerate(body) if set(_header_names(line)[2]) & set(_POSITION_NAMES[0])), 0)
    body = body[first:]
    sep, names, keys = _header_names(body[0][1])
    columns = {}
    for axis in range(3):
        found = [j for j, k in enumerate(keys) if k in _POSITION_NAMES[axis]]
        if found:
            columns[axis] = found[0]
    if 0 not in columns:
        raise ParticleFileError(
            f"{path}: no column for coordinate x in the header (columns: {', '.join(n.strip() for n in names)})"
        )
    rows = body[1:]
    if not rows:
        raise ParticleFileError(f"{path}: a CSV header without rows (no positions)")
    table = np.full((len(rows), len(names)), np.nan)
    for i, (k, line) in enumerate(rows):
        cells = line.split(sep) if sep else line.split()
        if len(cells) != len(names):
            raise ParticleFileError(f"{path}: line {k + 1} has {len(cells)} values, the header {len(names)}")
        for j, cell in enumerate(cells):
            try:
                table[i, j] = float(cell)
            except ValueError:
                if j in columns.values():
                    raise ParticleFileError(f"{path}: line {k + 1}: coordinate {cell.strip()!r} is not a number") from None
    points = np.stack([table[:, columns[a]] if a in columns else np.zeros(len(rows)) for a in range(3)], axis=1)
    fields = {names[j].strip().strip('"'): table[:, j] for j in range(len(names)) if not np.all(np.isnan(table[:, j]))}
    return RawParticles(points, fields, "CSV", missing=tuple(AXES[a] for a in range(3) if a not in columns))


def read_meshio(path: str) -> RawParticles:
    """Any point file meshio reads; point-data arrays are the fields."""
    import meshio

    said = io.StringIO()
    try:
        with contextlib.redirect_stdout(said), contextlib.redirect_stderr(said):
            mesh = meshio.read(path)
    except (Exception, SystemExit) as exc:  # meshio raises many types, or prints and exits
        why = " ".join(said.getvalue().split()) or str(exc) or type(exc).__name__
        raise ParticleFileError(f"{path}: meshio cannot read it ({why})") from None
    points = np.asarray(mesh.points, dtype=float)
    if points.ndim != 2 or points.shape[0] == 0:
        raise ParticleFileError(f"{path}: needs at least one point (no positions)")
    fields = {}
    for name, value in mesh.point_data.items():
        value = np.asarray(value)
        if value.ndim == 2 and value.shape[1] == 1:
            value = value[:, 0]
        if value.ndim == 1 and len(value) == len(points) and np.issubdtype(value.dtype, np.number):
            fields[name] = value.astype(float)
    return RawParticles(_three(points), fields, f"meshio ({os.path.splitext(path)[1] or 'no extension'})")


_VTK_TYPES = {
    "bit": None, "unsigned_char": "u1", "char": "i1", "unsigned_short": "u2", "short": "i2",
    "unsigned_int": "u4", "int": "i4", "unsigned_long": "u8", "long": "i8", "float": "f4",
    "double": "f8", "vtkidtype": "i4", "vtktypeint64": "i8", "vtktypeint32": "i4",
    "vtktypeuint64": "u8", "vtktypeuint32": "u4", "vtktypefloat32": "f4", "vtktypefloat64": "f8",
}


def is_legacy_polydata(path: str) -> bool:
    """A legacy VTK file (``# vtk DataFile``) whose dataset is POLYDATA (meshio reads only
    unstructured and structured legacy grids; DualSPHysics' PartVTK writes point sets so)."""
    with open(path, "rb") as fh:
        head = [fh.readline(256) for _ in range(4)]
    return head[0].startswith(b"# vtk DataFile") and head[3].strip().upper().startswith(b"DATASET POLYDATA")


class _LegacyVtk:
    """Sequential reader of a legacy VTK file's sections, ASCII or big-endian BINARY."""

    def __init__(self, path: str):
        self.path = path
        with open(path, "rb") as fh:
            self.data = fh.read()
        self.pos = 0
        self.line()  # "# vtk DataFile Version x.y"
        self.line()  # title
        mode = self.line().upper()
        if mode not in ("ASCII", "BINARY"):
            raise ParticleFileError(f"{path}: legacy VTK file neither ASCII nor BINARY ({mode!r})")
        self.binary = mode == "BINARY"

    def line(self) -> str:
        while self.pos < len(self.data):
            end = self.data.find(b"\n", self.pos)
            end = len(self.data) if end < 0 else end
            text = self.data[self.pos:end].decode("latin-1").strip()
            self.pos = end + 1
            if text:
                return text
        return ""

    def values(self, count: int, vtk_type: str) -> np.ndarray:
        code = _VTK_TYPES.get(vtk_type.lower())
        if code is None:
            raise ParticleFileError(f"{self.path}: legacy VTK data type {vtk_type!r} is not supported")
        if self.binary:
            size = count * int(code[1])
            raw = self.data[self.pos:self.pos + size]
            if len(raw) < size:
                raise ParticleFileError(f"{self.path}: legacy VTK file ends inside a data block")
            self.pos += size
            return np.frombuffer(raw, dtype=">" + code, count=count).astype(float)
        out, got = [], 0
        while got < count:
            line = self.line()
            if not line:
                raise ParticleFileError(f"{self.path}: legacy VTK file ends inside a data block")
            words = line.split()
            out.extend(words)
            got += len(words)
        try:
            return np.array(out[:count], dtype=float)
        except ValueError:
            raise ParticleFileError(f"{self.path}: legacy VTK data block with words that are not numbers") from None


def read_legacy_polydata(path: str) -> RawParticles:
    """Points and POINT_DATA (SCALARS, VECTORS, NORMALS, FIELD) of a legacy VTK POLYDATA file;
    the cells (VERTICES, LINES, ...) are skipped."""
    vtk = _LegacyVtk(path)
    points, fields, n = None, {}, None
    section = vtk.line()  # DATASET POLYDATA
    while True:
        section = vtk.line()
        if not section:
            break
        words = section.split()
        key = words[0].upper()
        if key == "POINTS":
            n = int(words[1])
            points = vtk.values(3 * n, words[2]).reshape(n, 3)
        elif key in ("VERTICES", "LINES", "POLYGONS", "TRIANGLE_STRIPS"):
            if len(words) == 3 and vtk.data[vtk.pos:vtk.pos + 7].upper() == b"OFFSETS":  # VTK 5.x
                n_off, n_conn = int(words[1]), int(words[2])
                vtk.values(n_off, vtk.line().split()[1])
                vtk.values(n_conn, vtk.line().split()[1])
            else:
                vtk.values(int(words[2]), "int")
        elif key in ("POINT_DATA", "CELL_DATA"):
            if key == "CELL_DATA":
                break  # point data come first in the files of particle codes; stop at cells
        elif key == "SCALARS":
            ncomp = int(words[3]) if len(words) > 3 else 1
            mark = vtk.pos
            if not vtk.line().upper().startswith("LOOKUP_TABLE"):
                vtk.pos = mark
            value = vtk.values(ncomp * n, words[2]).reshape(n, ncomp)
            fields[words[1]] = value[:, 0] if ncomp == 1 else value
        elif key in ("VECTORS", "NORMALS"):
            fields[words[1]] = vtk.values(3 * n, words[2]).reshape(n, 3)
        elif key == "FIELD":
            for _ in range(int(words[2])):
                name, ncomp, ntuples, vtk_type = vtk.line().split()[:4]
                value = vtk.values(int(ncomp) * int(ntuples), vtk_type).reshape(int(ntuples), int(ncomp))
                fields[name] = value[:, 0] if int(ncomp) == 1 else value
        elif key in ("METADATA", "INFORMATION", "NAME", "DATA", "COMPONENT_NAMES"):
            continue
        else:
            raise ParticleFileError(f"{path}: legacy VTK section {words[0]!r} is not supported")
    if points is None or n == 0:
        raise ParticleFileError(f"{path}: a legacy VTK file without points (no positions)")
    fields = {k: v for k, v in fields.items() if v.ndim == 1 and len(v) == n}
    return RawParticles(points, fields, "legacy VTK POLYDATA")


_VTK_XML_TYPES = {"Int8": "i1", "UInt8": "u1", "Int16": "i2", "UInt16": "u2", "Int32": "i4", "UInt32": "u4",
                  "Int64": "i8", "UInt64": "u8", "Float32": "f4", "Float64": "f8"}


def _xml_attr(element, name: str, default=None):
    for key, value in element.attrib.items():
        if key.lower() == name.lower():
            return value
    return default


def _xml_array(path: str, element, byte_order: str, header: str) -> np.ndarray:
    """One ``DataArray`` of a VTK XML file, ascii or (uncompressed) base64 binary, as (n, c)."""
    import base64

    vtk_type = _xml_attr(element, "type", "Float32")
    code = _VTK_XML_TYPES.get(vtk_type)
    if code is None:
        raise ParticleFileError(f"{path}: VTP DataArray type {vtk_type!r} is not supported")
    ncomp = int(_xml_attr(element, "NumberOfComponents", 1))
    fmt = (_xml_attr(element, "format", "ascii") or "ascii").lower()
    text = element.text or ""
    if fmt == "ascii":
        try:
            values = np.array(text.split(), dtype=float)
        except ValueError:
            raise ParticleFileError(f"{path}: VTP DataArray {_xml_attr(element, 'Name')!r} has words that are not numbers") from None
    elif fmt == "binary":
        raw = base64.b64decode("".join(text.split()))
        endian = "<" if byte_order == "LittleEndian" else ">"
        head = np.dtype(endian + header)
        size = int(np.frombuffer(raw[: head.itemsize], dtype=head)[0])
        values = np.frombuffer(raw[head.itemsize: head.itemsize + size], dtype=endian + code).astype(float)
    else:
        raise ParticleFileError(f"{path}: VTP data format {fmt!r} is not supported (ascii or inline binary)")
    if len(values) % ncomp:
        raise ParticleFileError(f"{path}: VTP DataArray {_xml_attr(element, 'Name')!r} does not hold whole tuples")
    return values.reshape(-1, ncomp)


def read_vtp(path: str) -> RawParticles:
    """A VTK XML PolyData file (``.vtp``, as SPHinXsys writes its particles; meshio does not read
    it): the Points and the PointData arrays, ascii or inline uncompressed binary."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ParticleFileError(f"{path}: not a readable VTK XML file ({exc})") from None
    if root.tag != "VTKFile" or _xml_attr(root, "type") != "PolyData":
        raise ParticleFileError(f"{path}: not a VTK PolyData file")
    if _xml_attr(root, "compressor"):
        raise ParticleFileError(f"{path}: compressed VTP is not supported (write it uncompressed or as .vtu)")
    byte_order = _xml_attr(root, "byte_order", "LittleEndian")
    header = {"UInt32": "u4", "UInt64": "u8"}[_xml_attr(root, "header_type", "UInt32")]
    pieces = root.findall("./PolyData/Piece")
    if not pieces:
        raise ParticleFileError(f"{path}: a VTP file without a Piece (no positions)")
    points, fields = [], {}
    for piece in pieces:
        array = piece.find("./Points/DataArray")
        if array is None:
            raise ParticleFileError(f"{path}: a VTP Piece without Points (no positions)")
        points.append(_xml_array(path, array, byte_order, header))
        for data in piece.findall("./PointData/DataArray"):
            value = _xml_array(path, data, byte_order, header)
            if value.shape[1] == 1:
                fields.setdefault(_xml_attr(data, "Name", "unnamed"), []).append(value[:, 0])
    points = np.concatenate(points)
    if len(points) == 0:
        raise ParticleFileError(f"{path}: needs at least one point (no positions)")
    fields = {k: np.concatenate(v) for k, v in fields.items() if sum(map(len, v)) == len(points)}
    return RawParticles(_three(points), fields, "VTK XML PolyData")


def detect_format(path: str) -> str:
    """``pysph-hdf5``, ``pysph-npz``, ``csv``, ``vtk-polydata``, ``vtp`` or ``meshio``, from the first
    bytes and the name."""
    with open(path, "rb") as fh:
        head = fh.read(8)
    ext = os.path.splitext(path)[1].lower()
    if head == _HDF5_MAGIC:
        import h5py

        try:
            with h5py.File(path, "r") as f:
                if "particles" in f and isinstance(f["particles"], h5py.Group):
                    return "pysph-hdf5"
        except OSError:
            pass
        return "meshio"
    if head[:4] == _ZIP_MAGIC and ext == ".npz":
        return "pysph-npz"
    if ext in (".csv", ".txt"):
        return "csv"
    if is_legacy_polydata(path):
        return "vtk-polydata"
    if ext == ".vtp":
        return "vtp"
    return "meshio"


def read_raw(path: str, file_format: str = "auto", array: str | None = None) -> RawParticles:
    """What the file holds, every coordinate x, y, z (N × 3), in ``file_format``."""
    if not os.path.isfile(path):
        raise ParticleFileError(f"{path}: no such file")
    fmt = detect_format(path)
    if file_format == "pysph":
        if fmt not in ("pysph-hdf5", "pysph-npz"):
            fmt = "pysph-npz" if path.lower().endswith(".npz") else "pysph-hdf5"
    elif file_format == "csv" or (file_format == "meshio" and fmt not in ("vtk-polydata", "vtp")):
        fmt = file_format
    if array is not None and not fmt.startswith("pysph"):
        raise ParticleFileError(f"{path}: particles.array applies to PySPH files only (this one is read as {fmt})", key="array")
    if fmt == "pysph-hdf5":
        return read_pysph_hdf5(path, array)
    if fmt == "pysph-npz":
        return read_pysph_npz(path, array)
    if fmt == "csv":
        return read_csv(path)
    if fmt == "vtk-polydata":
        return read_legacy_polydata(path)
    if fmt == "vtp":
        return read_vtp(path)
    return read_meshio(path)


# -- from what was read to a checked particle set --------------------------------------------


def _field(path: str, fields: dict, name: str, aliases=(), key: str = "volumes", purpose: str = "the volumes") -> tuple[str, np.ndarray]:
    for candidate in (name, *aliases):
        if candidate in fields:
            return candidate, fields[candidate]
    loose = {_column_key(k): k for k in fields}  # no case, no units in brackets
    for candidate in (name, *aliases):
        if _column_key(candidate) in loose:
            key = loose[_column_key(candidate)]
            return key, fields[key]
    wanted = " or ".join(dict.fromkeys((name, *aliases)))
    raise ParticleFileError(
        f"{path}: no field {wanted} for {purpose} (fields: {', '.join(sorted(fields)) or 'none'})", key=key
    )


def volumes_from_fields(path: str, fields: dict, how: str) -> tuple[np.ndarray | None, str]:
    """(V_b in file order or None for uniform, a description) for ``volumes: how``."""
    if how == "uniform":
        return None, "uniform δr^d"
    if "/" in how:
        top, bottom = (s.strip() for s in how.split("/", 1))
        if (top, bottom) == ("m", "rho"):
            (mname, m), (rname, rho) = _field(path, fields, "m", MASS_FIELDS[1:]), _field(path, fields, "rho", DENSITY_FIELDS[1:])
        else:
            (mname, m), (rname, rho) = _field(path, fields, top), _field(path, fields, bottom)
        with np.errstate(divide="ignore", invalid="ignore"):
            v = m / rho
        what = f"{mname}/{rname}"
    else:
        name, v = _field(path, fields, how)
        what = name
    bad = ~np.isfinite(v) | (v <= 0.0)
    if bad.any():
        k = int(np.argmax(bad))
        raise ParticleFileError(
            f"{path}: volumes {what}: {int(bad.sum())} not finite and positive (the first: particle {k}, {float(v[k])!r})",
            key="volumes",
        )
    return np.asarray(v, dtype=float), what


@dataclass(frozen=True)
class Axes:
    """The coordinates a set takes of its file's x, y, z (``select_axes``): ``index`` (d of 0, 1,
    2); ``plane`` the (axis, value) of each coordinate left out that is constant; ``extent`` the
    set's largest spread (the scale of "constant"); ``note`` and ``warning`` for the summary."""

    index: tuple
    plane: tuple = ()
    extent: float = 0.0
    note: str = ""
    warning: str = ""
    varying: tuple = ()  # the file's coordinates that vary (0, 1, 2): the set's own dimension

    @property
    def names(self) -> tuple:
        return tuple(AXES[a] for a in self.index)


def _names(axes) -> str:
    return ", ".join(AXES[a] for a in axes)


def _equal_to(points: np.ndarray, axes, missing=()) -> str:
    return " and ".join(f"{AXES[a]} = {float(np.median(points[:, a])):g}"
                        + (f" (the file has no {AXES[a]})" if AXES[a] in missing else "") for a in axes)


def select_axes(path: str, raw: RawParticles, dim: int, axes="auto") -> Axes:
    """The ``dim`` coordinates a set takes of its file's x, y, z (``raw.points``, N × 3), by
    ``particles.axes``: a tuple of names is taken as given; ``auto`` takes the first ``dim`` that
    vary (x–z for a 2-D DualSPHysics run, whose y is constant), the first ``dim`` when fewer
    vary.  A coordinate is constant when its spread is at most ``CONSTANT_SPREAD`` times the
    set's largest.  ParticleFileError (key ``dim`` or ``axes``) when a coordinate taken is
    constant while another varies: a flat set, of lower dimension than ``dim``."""
    points = raw.points[np.all(np.isfinite(raw.points), axis=1)]  # the others are refused by check_points
    spread = np.ptp(points, axis=0) if len(points) else np.zeros(3)
    extent = float(spread.max())
    flat = [len(points) < 2 or bool(s <= CONSTANT_SPREAD * extent) for s in spread]
    varying = [a for a in range(3) if not flat[a]]
    if axes == "auto":
        index = tuple(varying[:dim]) if len(varying) >= dim else tuple(range(dim))
    else:
        index = tuple(AXES.index(a) for a in axes)
    constant = [a for a in index if flat[a]]
    if constant and varying:
        if axes == "auto":
            raise ParticleFileError(
                f"{path}: every particle has {_equal_to(points, constant, raw.missing)}: a {len(varying)}-D set, and dim is "
                f"{dim}; use dim: {len(varying)} (axes auto picks {_names(varying)})", key="dim")
        use = (f"use axes [{_names(varying[:dim])}] (or auto)" if len(varying) >= dim else
               f"use dim: {len(varying)} with axes [{_names(varying)}] (or auto)")
        raise ParticleFileError(f"{path}: every particle has {_equal_to(points, constant, raw.missing)}, a coordinate of axes "
                                f"[{_names(index)}]: a {len(varying)}-D set; {use}", key="axes")
    left_out = [a for a in range(3) if a not in index]
    plane = tuple((a, float(np.median(points[:, a]))) for a in left_out if flat[a])
    note = warning = ""
    if axes != "auto" and index != tuple(range(dim)):
        note = f"axes {_names(index)} (particles.axes)"
    elif axes == "auto" and index != tuple(range(dim)):
        skipped = [a for a in range(max(index)) if a not in index]
        where = (f"the {'–'.join(AXES[a] for a in index)} plane" if dim == 2 else f"along {AXES[index[0]]}"
                 if dim == 1 else "")
        note = (f"axes {_names(index)} ({', '.join(f'{AXES[a]} is constant, {v:g}' for a, v in plane if a in skipped)}):"
                f" a {dim}-D run in {where}" + (", as DualSPHysics writes them" if index == (0, 2) else ""))
    dropped = [a for a in varying if a not in index]
    if axes == "auto" and dropped:
        ranges = ", ".join(f"{AXES[a]} in [{points[:, a].min():g}, {points[:, a].max():g}]" for a in dropped)
        note = f"axes {_names(index)} ({_names(dropped)} varies and is dropped)"
        warning = (f"{path}: {ranges} varies and is dropped: axes auto takes the first {dim} coordinates of "
                   f"{len(varying)} that vary (a projection); particles.dim: {len(varying)} takes them all, "
                   "particles.axes others")
    return Axes(index, plane, extent, note, warning, tuple(varying))


def take_axes(path: str, raw: RawParticles, axes: Axes, what: str = "particle {}", key: str = "axes") -> np.ndarray:
    """The coordinates ``axes`` of a file's particles (N × d), those of another file of the set
    (wall particles) too; ParticleFileError naming ``particles.KEY`` when one of them lies off
    the set's plane (a coordinate left out that is constant on the set)."""
    for a, value in axes.plane:
        off = np.abs(raw.points[:, a] - value) > CONSTANT_SPREAD * max(axes.extent, abs(value))
        if off.any():
            j = int(np.argmax(off))
            raise ParticleFileError(
                f"{path}: {what.format(j)} is at {AXES[a]} = {raw.points[j, a]:g}, off the fluid's {AXES[a]} = {value:g} "
                f"(the set takes axes {_names(axes.index)})", key=key)
    return np.ascontiguousarray(raw.points[:, list(axes.index)], dtype=float)


def check_points(path: str, x: np.ndarray, box, outside: str = "wrap") -> tuple[np.ndarray, int]:
    """(positions, number wrapped into the box) after the checks of the module docstring."""
    finite = np.all(np.isfinite(x), axis=1)
    if not finite.all():
        k = int(np.argmin(finite))
        raise ParticleFileError(f"{path}: {int((~finite).sum())} particles with coordinates that are not finite numbers (the first: particle {k})")
    n_wrapped = 0
    if box is not None:
        out = outside_box(x, box)
        n_wrapped = int(out.sum())
        if n_wrapped and outside == "error":
            k = int(np.argmax(out))
            raise ParticleFileError(
                f"{path}: {n_wrapped} particles outside the periodic box [0, L) (the first: particle {k} at "
                f"{np.array2string(x[k], precision=6)}; outside_box: wrap puts them in)", key="box",
            )
        x = wrap_into_box(x, box)
    pair = coincident_pair(x)
    if pair is not None:
        a, b = pair
        raise ParticleFileError(
            f"{path}: particles {a} and {b} are at the same position {np.array2string(x[a], precision=6)}"
        )
    return x, n_wrapped


@dataclass(frozen=True)
class FileParticles(PointSet):
    """Particles read from a file (see the module docstring): ``FileParticles(path, dim,
    spacing, box_lengths=None, volumes="uniform", array=None, file_format="auto",
    outside_box="wrap", walls=None, axes="auto")``.  ``axes`` chooses the file's coordinates
    (``select_axes``).  ``spacing`` is δr (the smoothing length is h = (h/δr) δr);
    ``box`` (side lengths, origin at 0) makes the set periodic, unless ``walls`` (a
    ``file_walls.FileWalls``) are given: the box's walled faces are then walls and its other faces
    free surfaces, and the wall particles of an extrapolated model are read with the fluid."""

    path: str
    dim: int
    spacing: float
    box_lengths: tuple | None = None
    volume_source: str = "uniform"
    array: str | None = None
    file_format: str = "auto"
    outside: str = "wrap"
    walls: object = None
    axes: str | tuple = "auto"
    check_h: bool = True  # a PySPH file's h must be the case's (config: particles.file_h)

    def _raw(self) -> RawParticles:
        """What the file holds (``read_raw``); ``arrays.ArrayParticles`` gives its arrays instead."""
        return read_raw(self.path, self.file_format, self.array)

    @cached_property
    def _read(self):
        raw = self._raw()
        wall = None
        if self.walls is not None and self.walls.source:
            raw, wall_raw, wall_path = self.walls.split(self.path, self.file_format, raw)
        axes = select_axes(self.path, raw, self.dim, self.axes)
        x = take_axes(self.path, raw, axes)
        if self.walls is not None and self.walls.source:
            wall = self.walls.wall_set(wall_path, wall_raw, axes, self.volume_source)
        box = self.box
        x, n_wrapped = check_points(self.path, x, box, self.outside)
        if self.walls is not None:
            rows = raw.rows if raw.rows is not None else np.arange(len(x))
            self.walls.check(self.path, x, rows, None if wall is None else wall[0])
        v, what = volumes_from_fields(self.path, raw.fields, self.volume_source)
        if box is not None:
            lower, extent = np.zeros(self.dim), box
        else:
            lower, extent = x.min(0), np.maximum(np.ptp(x, axis=0), 1e-300)
        order = morton_order(x, lower, extent)
        info = {"raw": raw, "n_wrapped": n_wrapped, "volumes": what, "order": order, "walls": wall, "axes": axes}
        source = order if raw.rows is None else raw.rows[order]
        return x[order], None if v is None else v[order], source, info

    def wall_particles(self, layers: int = 0) -> np.ndarray:
        """Positions of the file's wall particles (``walls.source``), in their file's order; the
        same array on every rank (``layers`` is a lattice's: a file's wall particles are its own)."""
        wall = self._read[3]["walls"]
        return np.zeros((0, self.dim)) if wall is None else wall[0]

    def wall_volumes(self, layers: int = 0) -> np.ndarray:
        """Volumes V_w of the wall particles: their own by ``volumes`` (``m/rho``: m_w/ρ_w), or δr^d."""
        x = self.wall_particles(layers)
        wall = self._read[3]["walls"]
        return np.full(len(x), self.spacing**self.dim) if wall is None or wall[1] is None else wall[1]

    def _points(self):
        x, v, _, _ = self._read
        return x, v

    @property
    def _uniform_by_construction(self) -> bool:
        return self.volume_source == "uniform"

    def check(self) -> None:
        """Read the file now (raises ParticleFileError)."""
        self._read

    @property
    def box(self) -> np.ndarray | None:
        """The periodic box, or None (no box, or a box whose faces are walls and free surfaces)."""
        if self.box_lengths is None or self.walls is not None:
            return None
        return np.asarray(self.box_lengths, float)

    @property
    def source_index(self) -> np.ndarray:
        """The file's index (row) of each particle, in global order."""
        return self._read[2]

    def point_field(self, name: str, key: str, purpose: str) -> np.ndarray:
        """The file's per-particle field ``name`` (matched as the volume fields are), in global
        order; a ParticleFileError naming ``particles.KEY`` and ``purpose`` when there is none."""
        info = self._read[3]
        _, values = _field(self.path, info["raw"].fields, name, key=key, purpose=purpose)
        values = np.asarray(values, dtype=float)
        if values.ndim != 1:
            raise ParticleFileError(f"{self.path}: field {name} for {purpose} has more than one component", key=key)
        return values[info["order"]]

    @cached_property
    def identity(self) -> np.ndarray | None:
        """Each particle's identity across the snapshots of a run (the first of ``IDENTITY_FIELDS``
        the file has), as int64 in global order; None without one, or when it is not integers
        that differ (``solve.warm.unique_identity`` is the same rule: kept here, particles may
        not import solve)."""
        info = self._read[3]
        for name in IDENTITY_FIELDS:
            try:
                _, values = _field(self.path, info["raw"].fields, name)
            except ParticleFileError:
                continue
            values = np.asarray(values, dtype=float)[info["order"]]
            if values.ndim != 1 or not np.all(np.isfinite(values)) or np.any(values != np.round(values)):
                return None
            values = values.astype(np.int64)
            return values if len(np.unique(values)) == len(values) else None
        return None

    @property
    def n_wrapped(self) -> int:
        """How many particles were outside the periodic box and wrapped into it."""
        return self._read[3]["n_wrapped"]

    @property
    def chosen_axes(self) -> Axes:
        """The coordinates of the file the set takes (``particles.axes``, ``select_axes``)."""
        return self._read[3]["axes"]

    @property
    def warning(self) -> str:
        """A line for the log when the set's reading dropped coordinates that vary ("" else)."""
        return self.chosen_axes.warning

    def smoothing_lengths(self) -> np.ndarray | None:
        """The per-particle smoothing lengths ``h`` of a PySPH file (its fluid array), in global
        order; None for other formats or without an ``h`` array."""
        raw, order = self._read[3]["raw"], self._read[3]["order"]
        if not raw.format.startswith("PySPH") or "h" not in raw.fields:
            return None
        return raw.fields["h"][order]

    @property
    def time(self) -> float | None:
        """The simulation time stored in the file (PySPH ``solver_data`` ``t``), if any."""
        return self._read[3]["raw"].time

    @property
    def summary(self) -> str:
        """One line on what was read, for the pipeline to print."""
        x, v, _, info = self._read
        raw = info["raw"]
        parts = [f"{len(x)} particles from {os.path.basename(self.path)} ({raw.format}"
                 + (f", array {raw.array}" if raw.array else "")
                 + (f", t = {raw.time:g}" if raw.time is not None else "") + ")"]
        if info["axes"].note:
            parts.append(info["axes"].note)
        h = self.smoothing_lengths()
        if h is not None and len(h) and not self.check_h:
            parts.append(f"the file's own h ({np.median(h):.6g}) ignored (file_h: ignore)")
        if v is None:
            parts.append(f"volumes δr^{self.dim} = {self.spacing ** self.dim:g}")
        else:
            parts.append(f"volumes {info['volumes']} in [{v.min():.6g}, {v.max():.6g}], mean δr^d × {v.mean() / self.spacing ** self.dim:.6f}")
        if info["n_wrapped"]:
            parts.append(f"{info['n_wrapped']} wrapped into the periodic box")
        if raw.left_out:
            parts.append(f"{raw.left_out} remote/ghost particles (tag ≠ 0) left out")
        if info["walls"] is not None:
            parts.append(_walls_summary(self.walls, info["walls"], self.spacing**self.dim))
        return "; ".join(parts)


def _walls_summary(walls, wall, uniform: float) -> str:
    """The file's wall particles in words: how many, where from, their volumes."""
    x, v, what = wall
    volumes = (f"volumes δr^d = {uniform:g}" if v is None else
               f"volumes {what} in [{v.min():.6g}, {v.max():.6g}]" if len(v) else "no volumes")
    return f"{len(x)} wall particles ({walls.source_text}), {volumes}"
