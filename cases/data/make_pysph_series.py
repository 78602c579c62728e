"""Writes data/series/<run>/: real PySPH runs kept as compact series of snapshots, and samples
shaped like DualSPHysics' and SPHinXsys' output made from the dam break (docs/real-runs.md).

Run it with PySPH's own virtual environment's Python (PySPH is not a dependency of sph_slepc)::

    python cases/data/make_pysph_series.py [--only NAME] [--workdir DIR] [--reuse]

Each run of ``RUNS`` is one of PySPH's own examples, its application run as the example's
``__main__`` runs it (without the ``post_process`` after it: plots, which need matplotlib) with
the command-line options given, in ``DIR/<run>/out`` (a temporary folder without ``--workdir``),
on one thread (``--no-openmp``); its wall-clock time is measured and written to
``DIR/<run>/run.json`` when it ends. ``--reuse`` keeps a finished run found there (the same
command) instead of running it again, e.g. to strip it again.

Of each run the snapshots at ``keep`` (times, matched to the output's ``solver_data`` t within
half a step; fewer than the run wrote, to keep all the series within a few MB) are stripped to
what sph_slepc reads, **in PySPH's own HDF5 layout** (``particles/<array>/arrays/<prop>`` with
PySPH's dataset attributes, the array's ``constants``, ``solver_data`` attributes ``t``, ``dt``,
``count``; gzip with shuffle, float64 kept): the fluid's x, y, m, rho, h, gid, p and the wall
array's x, y, m, rho, h, gid. The file keeps PySPH's name (``<example>_<count>.hdf5``).
Provenance is in each file's root attributes (``provenance_*``: the command line, the versions,
every parameter, the date, the wall-clock seconds of the run, this script) and in the run
folder's ``PROVENANCE.json`` (the same, and per snapshot t, count and measures of the flow).
"""
from __future__ import annotations

import argparse
import datetime
import json
import math
import os
import platform
import shlex
import shutil
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SERIES = os.path.join(HERE, "series")

FLUID_PROPS = ("x", "y", "m", "rho", "h", "gid", "p")
WALL_PROPS = ("x", "y", "m", "rho", "h", "gid")

# Taylor–Green (pysph.examples.taylor_green): L = 1, U = 1, periodic [0, 1)², nx² particles at
# ((i + ½) dx, (j + ½) dx), dx = 1/nx, hdx = 1 (h = dx), the quintic spline (support 3h),
# ν = U L/Re. dt chosen so that 0.05 is a whole number of steps, just below the example's own
# dt = min(CFL, 0.125 h²/ν) (SISPH: the viscous 0.125 h²/ν = 1.2254e-3; WCSPH: 0.25 h/(c0 + U) =
# 2.2502e-4).
TG_DT_SISPH = 0.05 / 41
# The step series: the run to step 82 (t = 0.1), its outputs at steps 79 to 82 kept.
TG_STEPS_TF = 82 * TG_DT_SISPH
TG_STEPS_KEPT = (79, 82)
TG_DT_WCSPH = 0.05 / 223
# The cavity (pysph.examples.cavity, TVF): dt = 0.25 h/(c0 + U) = 1/1716 at nx = 39, its own; to
# the example's own tf = 10 L/U (17 160 steps), an output every 1716 steps (t = 1, 2, ...).
CAVITY_DT = 0.25 / 39 / 11
# The dam break (pysph.examples.dam_break_2d, SISPH): the example's dt = 0.125 h/vref = 7.78e-4
# (h = 1.3·0.03, vref = sqrt(2 g 2)); 1/1300 just below it, so that 0.25 s is 325 steps.
DAM_DT = 1.0 / 1300


def sisph_taylor_green_parameters(tf: float, pfreq: int, **more) -> dict:
    """The provenance parameters of a SISPH Taylor–Green run of ``RUNS`` to ``tf``, an output every
    ``pfreq`` steps (and ``more``)."""
    return {
        "example": "pysph.examples.taylor_green (TaylorGreen)", "scheme": "sisph",
        "scheme_options": "SISPHScheme(alpha=0, has_ghosts=True, pref=p0, rho_cutoff=0.2, "
                          "internal_flow=True, gtvf=True)",
        "kernel": "QuinticSpline", "nx": 101, "re": 100.0, "L": 1.0, "U": 1.0, "rho0": 1.0,
        "c0": 10.0, "p0": 100.0, "hdx": 1.0, "dx": 1 / 101, "h": 1 / 101, "nu": 0.01,
        "dt": TG_DT_SISPH, "tf": tf, "pfreq": pfreq, "periodic": [[0.0, 1.0], [0.0, 1.0]], **more,
    }


def sisph_taylor_green_steps(**more) -> dict:
    """The run of ``RUNS`` of the SISPH Taylor–Green to step 82 with an output at every step, steps
    79 to 82 kept, without p (``more``: the example's options, e.g. ``perturb=0.1``, in its command
    line and its provenance)."""
    extra = [arg for key, value in more.items() for arg in (f"--{key}", repr(value))]
    return {
        "example": "pysph.examples.taylor_green", "app": "TaylorGreen",
        "args": ["--scheme", "sisph", "--nx", "101", "--re", "100", "--tf", repr(TG_STEPS_TF),
                 "--timestep", repr(TG_DT_SISPH), "--pfreq", "1", *extra],
        "output": "taylor_green",
        "keep": [count * TG_DT_SISPH for count in range(TG_STEPS_KEPT[0], TG_STEPS_KEPT[1] + 1)],
        "arrays": {"fluid": FLUID_PROPS[:-1]},
        "parameters": sisph_taylor_green_parameters(TG_STEPS_TF, 1, **more),
    }


RUNS = {
    "taylor-green-sisph-2d-n101": {
        "example": "pysph.examples.taylor_green", "app": "TaylorGreen",
        "args": ["--scheme", "sisph", "--nx", "101", "--re", "100", "--tf", "0.5",
                 "--timestep", repr(TG_DT_SISPH), "--pfreq", "41"],
        "output": "taylor_green",
        "keep": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5],  # of its outputs every 0.05: the budget of a few MB
        "arrays": {"fluid": FLUID_PROPS},
        "parameters": sisph_taylor_green_parameters(0.5, 41),
    },
    # The same run's first 0.1 L/U with an output at every step: consecutive snapshots of a real
    # ISPH run, the warm starts' smoothly moving series (four of them, without p: the budget of a
    # few MB).
    "taylor-green-sisph-2d-n101-steps": sisph_taylor_green_steps(),
    # The same from a perturbed lattice (the example's --perturb: each coordinate moved by a seeded
    # uniform [0, 0.1) dx): no symmetry of the flow's is left in the set.
    "taylor-green-sisph-perturbed-2d-n101-steps": sisph_taylor_green_steps(perturb=0.1),
    "taylor-green-wcsph-2d-n101": {
        "example": "pysph.examples.taylor_green", "app": "TaylorGreen",
        "args": ["--scheme", "wcsph", "--nx", "101", "--re", "100", "--tf", "0.5",
                 "--timestep", repr(TG_DT_WCSPH), "--pfreq", "446"],
        "output": "taylor_green",
        "keep": [0.0, 0.1, 0.3, 0.5],  # of its outputs every 0.1: the budget of a few MB in all
        "arrays": {"fluid": FLUID_PROPS},
        "parameters": {
            "example": "pysph.examples.taylor_green (TaylorGreen)", "scheme": "wcsph",
            "scheme_options": "WCSPHScheme(gamma=7, alpha=0, beta=0, hdx=1, h0=dx)",
            "kernel": "QuinticSpline", "nx": 101, "re": 100.0, "L": 1.0, "U": 1.0, "rho0": 1.0,
            "c0": 10.0, "p0": 100.0, "hdx": 1.0, "dx": 1 / 101, "h": 1 / 101, "nu": 0.01,
            "dt": TG_DT_WCSPH, "tf": 0.5, "pfreq": 446, "periodic": [[0.0, 1.0], [0.0, 1.0]],
        },
    },
    "cavity-tvf-2d-n39": {
        "example": "pysph.examples.cavity", "app": "LidDrivenCavity",
        "args": ["--nx", "39", "--re", "100", "--tf", "10", "--pfreq", "1716"],
        "output": "cavity",
        "keep": [0.0, 2.0, 4.0, 8.0, 9.0, 10.0],
        "arrays": {"fluid": FLUID_PROPS, "solid": WALL_PROPS},
        "parameters": {
            "example": "pysph.examples.cavity (LidDrivenCavity)", "scheme": "tvf",
            "scheme_options": "TVFScheme(rho0=1, c0=10, p0=100, pb=100)",
            "kernel": "QuinticSpline", "nx": 39, "re": 100.0, "L": 1.0, "Umax": 1.0, "rho0": 1.0,
            "c0": 10.0, "p0": 100.0, "hdx": 1.0, "dx": 1 / 39, "h": 1 / 39, "nu": 0.01,
            "dt": CAVITY_DT, "tf": 10.0, "pfreq": 1716, "ghost_extent": 5 / 39,
        },
    },
    "dam-break-sisph-2d": {
        "example": "pysph.examples.dam_break_2d", "app": "DamBreak2D",
        "args": ["--scheme", "sisph", "--tf", "2.5", "--timestep", repr(DAM_DT), "--pfreq", "325"],
        "output": "dam_break_2d",
        "keep": [0.0, 0.4, 0.6, 0.8, 1.0, 1.25, 1.5, 1.75, 2.0, 2.25, 2.5],
        "arrays": {"fluid": FLUID_PROPS, "boundary": WALL_PROPS},
        "parameters": {
            "example": "pysph.examples.dam_break_2d (DamBreak2D)", "scheme": "sisph",
            "scheme_options": "SISPHScheme(nu=0, alpha=0.05, gy=-9.81, pref=rho0 c0², "
                              "internal_flow=False, hg_correction=True, gtvf=True, symmetric=True)",
            "kernel": "QuinticSpline", "dx": 0.03, "hdx": 1.3, "h": 1.3 * 0.03, "rho0": 1000.0,
            "g": 9.81, "column": [1.0, 2.0], "container": [4.0, 4.0], "boundary_layers": 4,
            "vref": math.sqrt(2 * 9.81 * 2.0), "c0": 10 * math.sqrt(2 * 9.81 * 2.0),
            "dt": DAM_DT, "tf": 2.5, "pfreq": 325,
            "output_at_times": [0.4, 0.6, 0.8, 1.0],
        },
    },
}
COMMON_ARGS = ["--no-openmp", "-z", "-q"]


def command_of(name: str) -> list:
    """The example's command line: its application run as its ``__main__`` runs it, without the
    ``post_process`` after it (plots, which need matplotlib)::

        python -c "from <example> import <App>; <App>(fname='<output>').run()" <args> --no-openmp -z -q -d OUT
    """
    run = RUNS[name]
    code = f"from {run['example']} import {run['app']}; {run['app']}(fname=\"{run['output']}\").run()"
    return ["python", "-c", code, *run["args"], *COMMON_ARGS, "-d", "OUT"]


def run_example(name: str, folder: str, reuse: bool) -> dict:
    """Runs the example in ``folder/out`` (or reuses a finished run there); returns run.json's record."""
    record_path = os.path.join(folder, "run.json")
    command = command_of(name)
    if reuse and os.path.exists(record_path):
        with open(record_path) as f:
            record = json.load(f)
        if record["command"] == shlex.join(command):
            print(f"{name}: reusing the run in {folder} ({record['seconds']:.0f} s)")
            return record
    out = os.path.join(folder, "out")
    shutil.rmtree(out, ignore_errors=True)
    os.makedirs(folder, exist_ok=True)
    argv = [sys.executable if a == "python" else (out if a == "OUT" else a) for a in command]
    started = datetime.datetime.now(datetime.timezone.utc)
    t0 = time.perf_counter()
    with open(os.path.join(folder, "stdout.log"), "w") as log:
        subprocess.run(argv, check=True, cwd=folder, stdout=log, stderr=subprocess.STDOUT)
    seconds = time.perf_counter() - t0
    record = {"command": shlex.join(command), "seconds": round(seconds, 1),
              "started": started.isoformat(timespec="seconds"), "threads": 1}
    with open(record_path, "w") as f:
        json.dump(record, f, indent=1)
    print(f"{name}: ran in {seconds:.0f} s")
    return record


# Samples shaped like other codes' output, made from the dam break (not by those codes): the
# fluid of three snapshots (t = 0, after the impact on the far wall, the plunging wave).
SAMPLE_RUN = "dam-break-sisph-2d"
SAMPLE_TIMES = (0.0, 0.8, 1.5)
SAMPLE_NOTE = ("made by sph_slepc's cases/data/make_pysph_series.py from PySPH's dam_break_2d (SISPH) "
               "run {run}, t = {t:g} s (step {count}): the fluid array, not a {code} run")


def _fluid_of(path: str) -> dict:
    """The fluid array's x, y, u, v, m, rho, p, gid, its particles' ids (their index in the array)
    and solver_data t, count of a full snapshot."""
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        fl = f["particles/fluid/arrays"]
        out = {k: fl[k][()] for k in ("x", "y", "u", "v", "m", "rho", "p", "gid")}
        out["t"], out["count"] = float(f["solver_data"].attrs["t"]), int(f["solver_data"].attrs["count"])
    out["id"] = np.arange(len(out["x"]))  # the index in PySPH's array: its gid is unset (2^32 − 1) in a serial run
    return out


def write_partvtk(path: str, fluid: dict, title: str) -> None:
    """A legacy VTK file as DualSPHysics' PartVTK writes one (JSpVtkData::SaveVtk, v5): BINARY,
    big-endian; POINTS float32; one VERTICES cell a point; POINT_DATA: the first array as
    SCALARS (Idp: the particle's index in PySPH's array) with LOOKUP_TABLE, the others in a FIELD FieldData block (Vel float 3, Rhop,
    Mass, Press float, Type short: 3 = fluid, DualSPHysics' TpPartFluid). A 2-D DualSPHysics run
    lies in the x–z plane: PySPH's (x, y) are written as (x, 0, z)."""
    import numpy as np

    n = len(fluid["x"])
    zero = np.zeros(n)
    pos = np.stack([fluid["x"], zero, fluid["y"]], axis=1).astype(">f4")
    vel = np.stack([fluid["u"], zero, fluid["v"]], axis=1).astype(">f4")
    verts = np.stack([np.ones(n), np.arange(n)], axis=1).astype(">i4")
    fields = [("Vel", 3, "float", vel), ("Rhop", 1, "float", fluid["rho"].astype(">f4")),
              ("Mass", 1, "float", fluid["m"].astype(">f4")), ("Press", 1, "float", fluid["p"].astype(">f4")),
              ("Type", 1, "short", np.full(n, 3, dtype=">i2"))]
    out = [b"# vtk DataFile Version 3.0\n", title.encode("ascii")[:255] + b"\n", b"BINARY\n",
           b"DATASET POLYDATA\n", f"POINTS {n} float\n".encode(), pos.tobytes(), b"\n",
           f"VERTICES {n} {2 * n}\n".encode(), verts.tobytes(), b"\n", f"POINT_DATA {n}\n".encode(),
           b"SCALARS Idp int\n", b"LOOKUP_TABLE default\n", fluid["id"].astype(">i4").tobytes(), b"\n",
           f"FIELD FieldData {len(fields)}\n".encode()]
    for name, dim, vtk_type, data in fields:
        out += [f"{name} {dim} {n} {vtk_type}\n".encode(), data.tobytes(), b"\n"]
    with open(path + ".partial", "wb") as fh:
        fh.write(b"".join(out))
    os.replace(path + ".partial", path)


def write_sphinxsys_vtp(path: str, fluid: dict, note: str) -> None:
    """VTK XML PolyData as SPHinXsys' BodyStatesRecordingToVtp writes a body (``Piece Name``,
    ascii, ``Format`` capitalised): Points "Position" (Float32, 3 components, C++'s default six
    significant digits), PointData SortedParticle_ID (0, 1, ...) and OriginalParticle_ID (the
    particle's index in PySPH's array) (Int32), the
    scalars Density, Pressure, VolumetricMeasure (V = m/ρ) and the vector Velocity (Float32,
    fixed with 9 decimals), Verts one a point; the note as an XML comment after the header."""
    import numpy as np

    n = len(fluid["x"])

    def six(v):
        return " ".join(f"{x:g}" for x in v)

    def fixed(v):
        return " ".join(f"{x:.9f}" for x in v)

    pos = np.stack([fluid["x"], fluid["y"], np.zeros(n)], axis=1).ravel()
    vel = np.stack([fluid["u"], fluid["v"], np.zeros(n)], axis=1).ravel()
    text = ['<?xml version="1.0"?>\n', f"<!-- {note} -->\n",
            '<VTKFile type="PolyData" version="0.1" byte_order="LittleEndian">\n', " <PolyData>\n",
            f'  <Piece Name ="WaterBody" NumberOfPoints="{n}" NumberOfVerts="{n}">\n', "   <Points>\n",
            '    <DataArray Name="Position" type="Float32"  NumberOfComponents="3" Format="ascii">\n',
            f"    {six(pos)} \n", "    </DataArray>\n", "   </Points>\n", '   <PointData  Vectors="vector">\n']

    def array(name, vtk_type, body, ncomp=""):
        comps = f'  NumberOfComponents="{ncomp}"' if ncomp else ""
        return [f'    <DataArray Name="{name}" type="{vtk_type}"{comps} Format="ascii">\n', f"    {body} \n",
                "    </DataArray>\n"]

    text += array("SortedParticle_ID", "Int32", " ".join(map(str, range(n))))
    text += array("OriginalParticle_ID", "Int32", " ".join(map(str, fluid["id"])))
    text += array("Density", "Float32", fixed(fluid["rho"]))
    text += array("Pressure", "Float32", fixed(fluid["p"]))
    text += array("VolumetricMeasure", "Float32", fixed(fluid["m"] / fluid["rho"]))
    text += array("Velocity", "Float32", fixed(vel), ncomp="3")
    text += ["   </PointData>\n", "   <Verts>\n",
             '    <DataArray type="Int32"  Name="connectivity"  Format="ascii">\n',
             "    " + " ".join(map(str, range(n))) + " \n", "    </DataArray>\n",
             '    <DataArray type="Int32"  Name="offsets"  Format="ascii">\n',
             "    " + " ".join(map(str, range(1, n + 1))) + " \n", "    </DataArray>\n", "   </Verts>\n",
             "  </Piece>\n", " </PolyData>\n", "</VTKFile>\n"]
    with open(path + ".partial", "w") as fh:
        fh.write("".join(text))
    os.replace(path + ".partial", path)


def write_samples(folder: str, record: dict) -> None:
    """data/series/dualsphysics-dam-break-2d/Part_000{0,1,2}.vtk and
    data/series/sphinxsys-dam-break-2d/SPHBody_WaterBody_<step>.vtp from the dam break's
    snapshots at SAMPLE_TIMES, each folder with its PROVENANCE.json."""
    run = RUNS[SAMPLE_RUN]
    picked = chosen(snapshots(folder, run["output"]), list(SAMPLE_TIMES), run["parameters"]["dt"])
    for code, sub in (("DualSPHysics", "dualsphysics-dam-break-2d"), ("SPHinXsys", "sphinxsys-dam-break-2d")):
        target = os.path.join(SERIES, sub)
        os.makedirs(target, exist_ok=True)
        for old in os.listdir(target):
            os.remove(os.path.join(target, old))
        files = []
        for k, (t, count, dt, path) in enumerate(picked):
            fluid = _fluid_of(path)
            note = SAMPLE_NOTE.format(run=SAMPLE_RUN, t=t, count=count, code=code)
            if code == "DualSPHysics":
                name = f"Part_{k:04d}.vtk"
                write_partvtk(os.path.join(target, name), fluid, f"PartVTK-shaped sample {note}")
            else:
                name = f"SPHBody_WaterBody_{count:010d}.vtp"
                write_sphinxsys_vtp(os.path.join(target, name), fluid, f"SPHinXsys-shaped sample {note}")
            files.append({"file": name, "from": os.path.basename(path), "t": t, "count": count,
                          "n_particles": len(fluid["x"])})
        layout = ("DualSPHysics PartVTK (legacy VTK POLYDATA, BINARY big-endian, float32; the x-z plane)"
                  if code == "DualSPHysics" else "SPHinXsys BodyStatesRecordingToVtp (VTK XML PolyData, ascii)")
        provenance = {"what": f"a {code}-shaped sample, not a {code} run: " + layout, "from_run": SAMPLE_RUN,
                      "from_command": record["command"], "script": "cases/data/make_pysph_series.py",
                      "versions": versions(), "files": files}
        with open(os.path.join(target, "PROVENANCE.json"), "w") as f:
            json.dump(provenance, f, indent=1)
            f.write("\n")
        print(f"{sub}: {[f['file'] for f in files]}")


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--only", choices=sorted(RUNS), action="append",
                        help="this run only (repeatable; default: all)")
    parser.add_argument("--workdir", help="where the runs are made and kept (default: a temporary folder)")
    parser.add_argument("--reuse", action="store_true", help="keep a finished run found in the workdir")
    parser.add_argument("--run-only", action="store_true", help="run, and write no series")
    args = parser.parse_args(argv)
    names = args.only or list(RUNS)
    with contextlib_folder(args.workdir) as work:
        for name in names:
            folder = os.path.join(work, name)
            record = run_example(name, folder, args.reuse)
            if not args.run_only:
                write_series(name, folder, record)
                if name == SAMPLE_RUN:
                    write_samples(folder, record)


class contextlib_folder:
    """The given folder, or a temporary one removed at the end."""

    def __init__(self, path):
        self.path, self.tmp = path, None

    def __enter__(self):
        if self.path:
            os.makedirs(self.path, exist_ok=True)
            return os.path.abspath(self.path)
        self.tmp = tempfile.mkdtemp(prefix="pysph-series-")
        return self.tmp

    def __exit__(self, *exc):
        if self.tmp:
            shutil.rmtree(self.tmp, ignore_errors=True)


def pysph_seconds(folder: str, output: str) -> float | None:
    """PySPH's own 'Run took: S secs' from its log (the time steps alone, without setup)."""
    path = os.path.join(folder, "out", output + ".log")
    found = None
    with open(path) as f:
        for line in f:
            if "Run took:" in line:
                found = float(line.split("Run took:")[1].split()[0])
    return found


def snapshots(folder: str, output: str) -> list:
    """(t, count, dt, path) of every snapshot the run wrote, in order of count."""
    import h5py

    out = os.path.join(folder, "out")
    found = []
    for name in sorted(os.listdir(out)):
        if name.startswith(output + "_") and name.endswith(".hdf5"):
            with h5py.File(os.path.join(out, name), "r") as f:
                a = f["solver_data"].attrs
                found.append((float(a["t"]), int(a["count"]), float(a["dt"]), os.path.join(out, name)))
    return sorted(found, key=lambda s: s[1])


def chosen(found: list, keep: list, dt: float) -> list:
    """The snapshot nearest each wanted time (within half a step; a time missing is an error)."""
    picked = []
    for want in keep:
        near = [s for s in found if abs(s[0] - want) <= 0.5 * dt]
        if not near:
            raise SystemExit(f"make_pysph_series: no snapshot at t = {want} (have {[round(s[0], 6) for s in found]})")
        picked.append(near[-1])
    return picked


def flow_measures(name: str, path: str) -> dict:
    """Measures of the flow in a full snapshot (before stripping), for the provenance.

    Taylor–Green: the kinetic energy ½ Σ m |u|² over the exact ½ ρ0 L² U² e^(2bt)/2,
    b = −8π²/Re (u = −U e^(bt) cos 2πx sin 2πy). The cavity: the kinetic energy and the
    vertical centreline's smallest u (particles within dx of x = ½; Ghia et al. 1982: −0.21090
    at Re = 100). The dam break: the front (largest fluid x) and the highest fluid y within
    3 dx of the far wall x = 4."""
    import h5py
    import numpy as np

    with h5py.File(path, "r") as f:
        fl = f["particles/fluid/arrays"]
        x, y, m, u, v = (fl[k][()] for k in ("x", "y", "m", "u", "v"))
        t = float(f["solver_data"].attrs["t"])
    energy = 0.5 * float(np.sum(m * (u * u + v * v)))
    if name.startswith("taylor-green"):
        p = RUNS[name]["parameters"]
        b = -8 * math.pi ** 2 / p["re"]
        exact = 0.25 * p["rho0"] * p["L"] ** 2 * p["U"] ** 2 * math.exp(2 * b * t)
        return {"kinetic_energy": energy, "kinetic_energy_over_exact": energy / exact}
    if name.startswith("cavity"):
        dx = RUNS[name]["parameters"]["dx"]
        line = np.abs(x - 0.5) < dx
        return {"kinetic_energy": energy, "centreline_u_min": float(u[line].min()),
                "centreline_u_min_y": float(y[line][np.argmin(u[line])])}
    dx = RUNS[name]["parameters"]["dx"]
    wall = x > 4.0 - 3 * dx
    return {"kinetic_energy": energy, "front_x": float(x.max()),
            "far_wall_y_max": float(y[wall].max()) if wall.any() else None}


def strip(source: str, target: str, arrays: dict, provenance: dict) -> None:
    """Copies the arrays' props wanted (with PySPH's dataset attributes), the arrays' constants and
    solver_data into ``target`` (gzip + shuffle, written to a temporary name and renamed)."""
    import h5py

    partial = target + ".partial"
    with h5py.File(source, "r") as src, h5py.File(partial, "w") as dst:
        solver = dst.create_group("solver_data")
        for key, value in src["solver_data"].attrs.items():
            solver.attrs[key] = value
        for array, props in arrays.items():
            group = dst.create_group(f"particles/{array}")
            for key, value in src[f"particles/{array}"].attrs.items():
                group.attrs[key] = value
            src["particles"].copy(src[f"particles/{array}/constants"], group, "constants")
            out = group.create_group("arrays")
            for prop in props:
                data = src[f"particles/{array}/arrays/{prop}"]
                if not data.attrs["stored"]:
                    raise SystemExit(f"make_pysph_series: {source}: {array}.{prop} is not stored")
                copy = out.create_dataset(prop, data=data[()], compression="gzip", compression_opts=9,
                                          shuffle=True)
                for key, value in data.attrs.items():
                    copy.attrs[key] = value
        for key, value in provenance.items():
            dst.attrs["provenance_" + key] = value if isinstance(value, (str, int, float)) else json.dumps(value)
    os.replace(partial, target)


def versions() -> dict:
    """The versions that made the run."""
    import Cython
    import h5py
    import numpy as np
    import pysph

    return {"pysph": pysph.__version__, "python": platform.python_version(), "numpy": np.__version__,
            "cython": Cython.__version__, "h5py": h5py.__version__, "platform": platform.platform()}


def write_series(name: str, folder: str, record: dict) -> None:
    """Strips the snapshots wanted into data/series/<name>/ with PROVENANCE.json; old files go."""
    run = RUNS[name]
    found = snapshots(folder, run["output"])
    picked = chosen(found, run["keep"], run["parameters"]["dt"])
    target = os.path.join(SERIES, name)
    os.makedirs(target, exist_ok=True)
    for old in os.listdir(target):
        if old.endswith(".hdf5"):
            os.remove(os.path.join(target, old))
    common = {
        "run": name, "command": record["command"], "script": "cases/data/make_pysph_series.py",
        "versions": versions(), "parameters": run["parameters"], "date": record["started"],
        "seconds": record["seconds"], "pysph_run_seconds": pysph_seconds(folder, run["output"]),
        "threads": record["threads"], "arrays": {k: list(v) for k, v in run["arrays"].items()},
    }
    measures = [flow_measures(name, s[3]) for s in found]
    table = []
    for t, count, dt, path in picked:
        base = os.path.basename(path)
        strip(path, os.path.join(target, base), run["arrays"],
              {**common, "output": base, "t": t, "count": count})
        table.append({"file": base, "t": t, "count": count, "dt": dt,
                      **measures[[s[3] for s in found].index(path)]})
    every = [{"t": s[0], "count": s[1], **mm} for s, mm in zip(found, measures)]
    partial = os.path.join(target, "PROVENANCE.json.partial")
    with open(partial, "w") as f:
        json.dump({**common, "snapshots": table, "every_output": every}, f, indent=1)
        f.write("\n")
    os.replace(partial, os.path.join(target, "PROVENANCE.json"))
    size = sum(os.path.getsize(os.path.join(target, f)) for f in os.listdir(target))
    print(f"{name}: {len(table)} snapshots, t = {[round(s['t'], 6) for s in table]}, {size / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
