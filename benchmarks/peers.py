"""Time against error of κ = λ_max/λ_min: the project's whole run beside its peers, on a perfect
periodic lattice (exact κ by Eq. (20)) and on a jittered set of the same size.

    ./run.sh python benchmarks/peers.py                          # 2-D n = 300 (N = 90 000), 1 rank
    ./run.sh python benchmarks/peers.py --n 80 --repeats 3       # a quick look
    OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none \\
      OMPI_MCA_rmaps_base_oversubscribe=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 \\
      mpiexec -n 2 .venv/bin/python benchmarks/peers.py --n 300  # the issue's comparison, 2 ranks

At n = 300 under load (2 ranks, 4 engineers on 2 cores) the lattice alone takes well over half an
hour (SLEPc defaults at 1e-6: 454 s; the project at 1e-6: 147 s), and SciPy's shift-invert
needs more than 2.5 GB: ``--sets``, ``--peers``, ``--tols`` choose a subset.

Rows, every one on the SAME matrix -L of the same positions (``solve.petsc.matrix.assemble_matrix``):

* ``project``: ``pipeline.run_case`` with the pipeline's defaults and ``solve.tol`` = the error
  wanted (``--project-tols``); its time is the whole run (assembly, components, both solves).
* ``slepc-defaults``: SLEPc Krylov–Schur as it comes (nev 1, its ncv, no options but the
  tolerance); λ_min with the constant vector as deflation space, λ_max of the plain matrix.
* ``arpack-si``: SciPy ``eigsh``: λ_max with which='LA'; λ_min by shift-invert with SuperLU at a
  small negative shift σ = -1e-3·mean(diag) (k = 2: the null eigenvalue 0 comes out too and is
  dropped); ``eigsh`` factors A - σI itself (SuperLU, COLAMD ordering; the same done here, so
  that the solves can be counted).  Its fill is large: at 2-D N = 90 000 this row alone took
  more than 2.5 GB (rank 0), so leave it out with ``--peers`` where memory is short.
* ``arpack-pinned``: λ_max as above; λ_min as the largest eigenvalue of the pseudo-inverse on the
  mean-free vectors, applied by the SuperLU factors of the pinned (N-1)×(N-1) matrix (row and
  column 0 removed: symmetric positive definite): x = P [0; A_p⁻¹ (Pb)_{1:}], P = I - 11ᵀ/N.
  This is exact, not an approximation: for b ⊥ 1 it gives the mean-free solution of Ax = b.
* ``lobpcg-pyamg``: SciPy ``lobpcg``, λ_min preconditioned by a PyAMG smoothed-aggregation
  V-cycle (set-up timed), the constant as constraint Y, block size 4 (``--lobpcg-block``; SciPy
  1.10's LOBPCG stagnates with block 1 on the near-degenerate bottom of the spectrum), at most 200
  iterations; λ_max unpreconditioned, block 1, at most 5 000 iterations (a row that stops there
  says so and keeps the error it reached).  LOBPCG's tol is an absolute residual (of every
  block vector): it gets tol × mean(diag).  PyAMG is optional: without it the row is
  skipped with a message.
* ``lobpcg-pyamg-arpack``: the same λ_min, λ_max by ARPACK (``eigsh``, which='LA'), as in
  ``arpack-*``: the strongest peer at 2-D N = 10⁶ (``--sets jittered --n 1000``).

The SciPy peers run on rank 0 (they are serial; other ranks sleep meanwhile).  A peer's *total* is its
solves plus the median time of ``assemble_matrix`` (it needs the matrix too); the ratios compare
the project's whole run with that total, against the fastest row of each peer whose κ error is
equal or better (errors below the floor max(1e-14, 10 κ ε) count as equal: the reference's own
round-off).  The jittered set's reference is SLEPc at residual 1e-12 (ncv 64, computed once;
checked against dense LAPACK when N ≤ 4 000).  "MatMult" is PETSc's count of MatMult calls
(every matrix, so multigrid levels too), for SciPy rows the products with A (λ_min rows of ARPACK:
SuperLU solves).  Medians over ``--repeats``, the rows of one repeat interleaved.  Output:
benchmarks/out/peers-d{dim}-n{n}-r{ranks}.{csv,json,png} and -ratios.csv (every sample is also appended to
-progress.jsonl as it comes, for runs stopped half-way).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
import warnings

from sph_slepc.runtime import set_environment_defaults

set_environment_defaults()  # before NumPy is imported, as ``python -m sph_slepc`` does

import numpy as np  # noqa: E402
from mpi4py import MPI
from petsc4py import PETSc

PETSc.Log.begin()  # for the MatMult counts: before any PETSc object exists

from slepc4py import SLEPc  # noqa: E402

import _util  # noqa: E402
from sph_slepc import theory  # noqa: E402
from sph_slepc.kernels import make_kernel  # noqa: E402
from sph_slepc.solve.petsc.matrix import constant_vector  # noqa: E402
from sph_slepc.pipeline import run_case  # noqa: E402
from sph_slepc.solve.petsc.matrix import assemble_matrix  # noqa: E402

#: The issue's targets: project / peer at equal or better κ error, per set.
TARGETS = {"jittered": {"slepc-defaults": 0.1, "arpack-si": 1 / 30, "arpack-pinned": 1 / 30,
                        "lobpcg-pyamg-arpack": 0.1},
           "lattice": {"slepc-defaults": 0.2, "arpack-si": 0.1, "arpack-pinned": 0.1}}
PEERS = ("slepc-defaults", "arpack-si", "arpack-pinned", "lobpcg-pyamg", "lobpcg-pyamg-arpack")


# -- the peers: each returns {"lambda_min", "lambda_max", "matmult_min", "matmult_max", "note"} --

def slepc_defaults_solve(mat, which: str, tol: float, deflation=(), ncv=None, max_it=None):
    """SLEPc Krylov–Schur with its defaults but the tolerance (``ncv``/``max_it`` only for the
    reference): (eigenvalue or NaN, MatMult calls on this rank, note)."""
    counter = _util.MatMultCounter()
    before = counter.count()
    eps = SLEPc.EPS().create(comm=mat.getComm())
    try:
        eps.setOperators(mat)
        eps.setProblemType(SLEPc.EPS.ProblemType.HEP)
        eps.setWhichEigenpairs(SLEPc.EPS.Which.SMALLEST_REAL if which == "smallest"
                               else SLEPc.EPS.Which.LARGEST_REAL)
        eps.setTolerances(tol=tol, max_it=max_it)
        if ncv:
            eps.setDimensions(nev=1, ncv=ncv)
        if deflation:
            eps.setDeflationSpace(list(deflation))
        eps.solve()
        ok = eps.getConverged() >= 1 and eps.getConvergedReason() > 0
        value = eps.getEigenvalue(0).real if ok else float("nan")
        note = "" if ok else f"{which}: not converged ({eps.getConvergedReason()}, {eps.getIterationNumber()} it)"
        return value, counter.count() - before, note
    finally:
        eps.destroy()


def peer_slepc_defaults(mat, A, tol):
    const = constant_vector(mat)
    lmin, mm_min, n1 = slepc_defaults_solve(mat, "smallest", tol, [const])
    lmax, mm_max, n2 = slepc_defaults_solve(mat, "largest", tol)
    const.destroy()
    return {"lambda_min": lmin, "lambda_max": lmax, "matmult_min": mm_min, "matmult_max": mm_max,
            "note": "; ".join(n for n in (n1, n2) if n)}


class _Counted:
    """A LinearOperator that counts its products (columns)."""

    def __init__(self, n, apply):
        from scipy.sparse.linalg import LinearOperator

        self.calls = 0

        def matvec(x):
            self.calls += 1
            return apply(x)

        def matmat(X):
            self.calls += X.shape[1]
            return apply(X)

        self.op = LinearOperator((n, n), matvec=matvec, matmat=matmat, dtype=float)


def _arpack_max(A, tol):
    from scipy.sparse.linalg import eigsh

    counted = _Counted(A.shape[0], A.dot)
    v0 = np.random.default_rng(0).standard_normal(A.shape[0])  # SciPy's own start is unseeded
    vals = eigsh(counted.op, k=1, which="LA", tol=tol, v0=v0, return_eigenvectors=False)
    return float(vals.max()), counted.calls


def peer_arpack_si(mat, A, tol):
    from scipy.sparse.linalg import eigsh

    sigma = -1e-3 * float(A.diagonal().mean())
    calls = {"n": 0}
    # what eigsh(A, sigma=σ) does inside (SuperLU of A - σI, SciPy's default COLAMD ordering),
    # written out so that the solves can be counted
    from scipy.sparse.linalg import LinearOperator, splu
    import scipy.sparse as sp

    lu = splu((A - sigma * sp.identity(A.shape[0], format="csr")).tocsc())

    def solve(b):
        calls["n"] += 1
        return lu.solve(np.asarray(b, dtype=float))

    opinv = LinearOperator(A.shape, matvec=solve, dtype=float)
    vals = eigsh(A, k=2, sigma=sigma, which="LM", OPinv=opinv, tol=tol, return_eigenvectors=False)
    lmin = float(np.max(vals))
    lmax, mm_max = _arpack_max(A, tol)
    note = "" if np.min(np.abs(vals)) < 1e-6 * lmin + 1e-12 else f"null eigenvalue not found: {vals}"
    return {"lambda_min": lmin, "lambda_max": lmax, "matmult_min": calls["n"], "matmult_max": mm_max,
            "note": note}


def peer_arpack_pinned(mat, A, tol):
    from scipy.sparse.linalg import eigsh, splu

    n = A.shape[0]
    lu = splu(A[1:, 1:].tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
              options={"SymmetricMode": True})

    def pseudo_inverse(b):
        b = np.asarray(b, dtype=float).reshape(n, -1)
        b = b - b.mean(axis=0)
        x = np.zeros_like(b)
        x[1:] = lu.solve(np.ascontiguousarray(b[1:]))
        return (x - x.mean(axis=0)).reshape(-1) if x.shape[1] == 1 else x - x.mean(axis=0)

    counted = _Counted(n, pseudo_inverse)
    v0 = np.random.default_rng(0).standard_normal(n)
    v0 -= v0.mean()
    vals = eigsh(counted.op, k=1, which="LA", tol=tol, v0=v0, return_eigenvectors=False)
    lmin = 1.0 / float(vals.max())
    lmax, mm_max = _arpack_max(A, tol)
    return {"lambda_min": lmin, "lambda_max": lmax, "matmult_min": counted.calls, "matmult_max": mm_max,
            "note": ""}


def peer_lobpcg_pyamg(mat, A, tol, block=4, max_it_min=200, max_it_max=5000, top="lobpcg"):
    import pyamg
    from scipy.sparse.linalg import lobpcg

    n = A.shape[0]
    scale = float(A.diagonal().mean())
    rng = np.random.default_rng(0)
    ml = pyamg.smoothed_aggregation_solver(A, B=np.ones((n, 1)), symmetry="hermitian")
    vcycles = {"n": 0}
    prec = ml.aspreconditioner(cycle="V")

    def apply_prec(x):
        vcycles["n"] += 1 if x.ndim == 1 else x.shape[1]
        return prec @ x

    from scipy.sparse.linalg import LinearOperator
    M = LinearOperator(A.shape, matvec=apply_prec, matmat=apply_prec, dtype=float)
    Y = np.full((n, 1), 1.0 / np.sqrt(n))
    notes = []
    a_min = _Counted(n, A.dot)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        vals, _ = lobpcg(a_min.op, rng.standard_normal((n, block)), M=M, Y=Y, tol=tol * scale,
                         maxiter=max_it_min, largest=False)
        lmin = float(np.min(vals))
        if top == "arpack":
            lmax, matmult_max = _arpack_max(A, tol)
        else:
            a_max = _Counted(n, A.dot)
            vals, _ = lobpcg(a_max.op, rng.standard_normal((n, 1)), tol=tol * scale, maxiter=max_it_max,
                             largest=True)
            lmax, matmult_max = float(np.max(vals)), a_max.calls
    notes += sorted({str(w.message).splitlines()[0][:80] for w in caught})
    return {"lambda_min": lmin, "lambda_max": lmax, "matmult_min": a_min.calls, "matmult_max": matmult_max,
            "note": "; ".join([f"{vcycles['n']} V-cycles, {len(ml.levels)} levels"] + notes)}


def peer_lobpcg_pyamg_arpack(mat, A, tol, **lobpcg_kw):
    """``lobpcg-pyamg``'s λ_min (LOBPCG + PyAMG smoothed aggregation) with λ_max by ARPACK
    (``eigsh``, which='LA'), the strongest serial peer of both ends."""
    return peer_lobpcg_pyamg(mat, A, tol, top="arpack", **lobpcg_kw)


SCIPY_PEERS = {"arpack-si": peer_arpack_si, "arpack-pinned": peer_arpack_pinned, "lobpcg-pyamg": peer_lobpcg_pyamg,
               "lobpcg-pyamg-arpack": peer_lobpcg_pyamg_arpack}


# -- running -----------------------------------------------------------------------------------

def _idle_until_root_is_done(comm):
    """Other ranks sleep (rather than spin in MPI's busy wait, which would take a core from the
    serial SciPy peer on a 2-core machine) until rank 0 reaches this point too."""
    request = comm.Ibarrier()
    if comm.rank != 0:
        while not request.Test():
            time.sleep(0.002)
    else:
        request.Wait()


def run_peer(comm, peer, mat, A, tol, lobpcg_kw=None):
    """One peer once: (answer dict, seconds).  SciPy peers on rank 0, the others waiting."""
    comm.Barrier()
    t0 = time.perf_counter()
    if peer == "slepc-defaults":
        answer = peer_slepc_defaults(mat, A, tol)
        for key in ("matmult_min", "matmult_max"):
            answer[key] = int(comm.allreduce(answer[key], op=MPI.MAX))
    else:
        answer = None
        if comm.rank == 0:
            try:
                answer = SCIPY_PEERS[peer](mat, A, tol, **(lobpcg_kw if peer.startswith("lobpcg") else {}))
            except Exception as exc:  # a peer that fails is a result, not a crash of the benchmark
                answer = {"lambda_min": np.nan, "lambda_max": np.nan, "matmult_min": None,
                          "matmult_max": None, "note": f"failed: {type(exc).__name__}: {exc}"[:200]}
        _idle_until_root_is_done(comm)
        answer = comm.bcast(answer, root=0)
    seconds = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    return answer, seconds


def run_project(comm, case):
    counter = _util.MatMultCounter()
    before = counter.count()
    comm.Barrier()
    t0 = time.perf_counter()
    res = run_case(case, comm, quiet=True)
    seconds = comm.allreduce(time.perf_counter() - t0, op=MPI.MAX)
    mm = comm.allreduce(counter.count() - before, op=MPI.MAX)
    methods = ", ".join(f"{k.split('_')[1]}: {v.get('method', '?')}" for k, v in (res.solves or {}).items())
    return {"lambda_min": res.lambda_min, "lambda_max": res.lambda_max, "matmult_min": None,
            "matmult_max": None, "matmult_all": int(mm), "note": methods,
            "stages_s": dict(res.timings)}, seconds


def reference(comm, label, case, mat, kernel, say, args=None):
    """(λ_min, λ_max, where from) of the set."""
    particles = case.particles
    if particles.is_perfect_periodic_lattice:
        s = theory.lattice_summary(kernel, particles)
        return s["lambda_min_exact"], s["lambda_max_exact"], "exact, Eq. (20)"
    t0 = time.perf_counter()
    if args is not None and args.reference == "project":
        tol = args.reference_tol
        res = run_case(_util.make_case(particles.dim, particles.n, particles.jitter, tol, case.kernel.name,
                                       case.kernel.h_over_dr, name=label), comm, quiet=True)
        est = res.condition_number_error_estimate
        return res.lambda_min, res.lambda_max, (f"the project's whole run at tol {tol:g}, κ's relative error "
                                                f"estimate {est:.1e} ({time.perf_counter() - t0:.1f} s)")
    const = constant_vector(mat)
    lmin, _, n1 = slepc_defaults_solve(mat, "smallest", 1e-12, [const], ncv=64, max_it=100000)
    lmax, _, n2 = slepc_defaults_solve(mat, "largest", 1e-12, ncv=64, max_it=100000)
    const.destroy()
    if n1 or n2:
        raise RuntimeError(f"reference did not converge: {n1} {n2}")
    where = f"SLEPc Krylov–Schur, residual 1e-12, ncv 64 ({time.perf_counter() - t0:.1f} s)"
    if mat.getSize()[0] <= 4000:
        A = _util.gather_csr(mat)
        if comm.rank == 0:
            dense = np.linalg.eigvalsh(A.toarray())
            where += (f"; dense LAPACK agrees to {abs(dense[1] / lmin - 1):.1e} (λ_min), "
                      f"{abs(dense[-1] / lmax - 1):.1e} (λ_max)")
        where = comm.bcast(where, root=0)
    return lmin, lmax, where


def bench_set(comm, label, case, args, say):
    kernel = make_kernel(case.kernel.name, case.particles.dim, case.kernel.h_over_dr, case.particles.spacing)
    say(f"[{label}] N = {case.particles.n_particles}: assembling")
    mats, t_asm = [], []
    for _ in range(max(1, args.repeats)):
        m, dt = _util.wall(comm, assemble_matrix, case.particles, kernel, comm)
        mats.append(_util.petsc_mat(m))
        t_asm.append(dt)
    mat = mats[0]
    for m in mats[1:]:
        m.destroy()
    assembly_s = _util.median(t_asm)
    A = _util.gather_csr(mat)
    ref_min, ref_max, ref_where = reference(comm, label, case, mat, kernel, say, args)
    ref_kappa = ref_max / ref_min
    floor = max(1e-14, 10 * ref_kappa * np.finfo(float).eps)
    nnz = comm.bcast(A.nnz if comm.rank == 0 else None, root=0)
    say(f"[{label}] assembly {assembly_s:.3f} s (median), {nnz} non-zeros; "
        f"reference κ = {ref_kappa:.15g} ({ref_where})")

    configs = [("project", t) for t in args.project_tols]
    for peer in args.peers:
        configs += [(peer, t) for t in args.tols]
    samples = {c: [] for c in configs}
    answers = {}
    for r in range(args.repeats):
        for cfg in configs:
            peer, tol = cfg
            if peer == "project":
                ans, dt = run_project(comm, _util.make_case(case.particles.dim, case.particles.n,
                                                            case.particles.jitter, tol, case.kernel.name,
                                                            case.kernel.h_over_dr, name=label))
            else:
                ans, dt = run_peer(comm, peer, mat, A, tol, {"block": args.lobpcg_block})
            samples[cfg].append(dt)
            answers[cfg] = ans
            if comm.rank == 0:  # every sample as it comes, so a run stopped half-way keeps them
                with open(args.progress, "a") as fh:
                    fh.write(json.dumps({"set": label, "peer": peer, "tol": tol, "repeat": r, "seconds": dt,
                                         "lambda_min": ans["lambda_min"], "lambda_max": ans["lambda_max"],
                                         "lambda_min_ref": ref_min, "lambda_max_ref": ref_max,
                                         "note": ans.get("note", "")}) + "\n")
            kappa = ans["lambda_max"] / ans["lambda_min"]
            say(f"  [{label}] repeat {r + 1}/{args.repeats} {peer:<15} tol {tol:.0e}: {dt:8.3f} s, errors "
                f"λ_min {abs(ans['lambda_min'] / ref_min - 1):.1e} λ_max {abs(ans['lambda_max'] / ref_max - 1):.1e} "
                f"κ {abs(kappa / ref_kappa - 1):.1e}" + (f"  ({ans['note']})" if ans.get("note") and r == 0 else ""))
    mat.destroy()

    rows = []
    for cfg in configs:
        peer, tol = cfg
        ans = answers[cfg]
        solve_s = _util.median(samples[cfg])
        kappa = ans["lambda_max"] / ans["lambda_min"]
        rows.append({
            "set": label, "N": case.particles.n_particles, "peer": peer, "tol": tol,
            "total_s": solve_s if peer == "project" else solve_s + assembly_s,
            "solve_s": solve_s, "assembly_s": assembly_s if peer != "project" else ans["stages_s"].get("assembly"),
            "times_s": samples[cfg],
            "lambda_min": ans["lambda_min"], "lambda_max": ans["lambda_max"], "kappa": kappa,
            "err_lambda_min": abs(ans["lambda_min"] / ref_min - 1),
            "err_lambda_max": abs(ans["lambda_max"] / ref_max - 1),
            "err_kappa": abs(kappa / ref_kappa - 1),
            "matmult_min": ans.get("matmult_min"), "matmult_max": ans.get("matmult_max"),
            "matmult_all": ans.get("matmult_all"),
            "ranks": comm.size if peer in ("project", "slepc-defaults") else 1,
            "note": ans.get("note", ""), "stages_s": ans.get("stages_s"),
            "kappa_ref": ref_kappa, "reference": ref_where, "error_floor": floor,
        })
    return rows


def ratios(rows):
    """Per project row and peer: project total / the fastest peer total at equal or better κ error."""
    out = []
    for proj in (r for r in rows if r["peer"] == "project"):
        floor = proj["error_floor"]
        wanted = max(proj["err_kappa"], floor)
        for peer in PEERS:
            cands = [r for r in rows if r["peer"] == peer and r["set"] == proj["set"] and np.isfinite(r["total_s"])]
            if not cands:
                continue
            good = [r for r in cands if r["err_kappa"] <= wanted]
            if good:
                best, reached = min(good, key=lambda r: r["total_s"]), True
            else:  # the peer never reached the project's error: its most accurate row, a bound
                best, reached = min(cands, key=lambda r: r["err_kappa"]), False
            target = TARGETS[proj["set"]].get(peer)
            ratio = proj["total_s"] / best["total_s"]
            out.append({"set": proj["set"], "project_tol": proj["tol"], "project_err_kappa": proj["err_kappa"],
                        "project_s": proj["total_s"], "peer": peer, "peer_tol": best["tol"],
                        "peer_err_kappa": best["err_kappa"], "peer_s": best["total_s"], "ratio": ratio,
                        "peer_reached_error": reached, "target": target,
                        # not reached and above the target: unknown (the peer might get there faster)
                        "meets_target": None if not target else (True if ratio <= target else
                                                                 (False if reached else None))})
    return out


def fmt(x, spec):
    return "—" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, spec)


def print_tables(rows, rat, header):
    print(header)
    print(f"{'set':<9}{'peer':<16}{'tol':>7}{'total s':>9}{'solve s':>9}{'err λmin':>10}{'err λmax':>10}"
          f"{'err κ':>10}{'MatMult min/max/all':>22}  note")
    for r in rows:
        mm = "/".join(fmt(r.get(k), "d") for k in ("matmult_min", "matmult_max", "matmult_all"))
        print(f"{r['set']:<9}{r['peer']:<16}{r['tol']:7.0e}{r['total_s']:9.3f}{r['solve_s']:9.3f}"
              f"{r['err_lambda_min']:10.1e}{r['err_lambda_max']:10.1e}{r['err_kappa']:10.1e}{mm:>22}  {r['note'][:70]}")
    print()
    print("project / peer at equal or better error of κ (total seconds; * the peer never reached the "
          "project's error: its most accurate row, so the true ratio is smaller)")
    print(f"{'set':<9}{'project tol':>12}{'err κ':>10}{'project s':>10}  {'peer':<16}{'peer tol':>9}{'err κ':>10}"
          f"{'peer s':>9}{'ratio':>9}{'target':>9}  met")
    for q in rat:
        target = "—" if q["target"] is None else (f"1/{1 / q['target']:.0f}" if q["target"] < 0.1 else f"{q['target']:g}")
        met = ("—" if q["target"] is None else "?") if q["meets_target"] is None else ("yes" if q["meets_target"] else "no")
        print(f"{q['set']:<9}{q['project_tol']:12.0e}{q['project_err_kappa']:10.1e}{q['project_s']:10.3f}  "
              f"{q['peer']:<16}{q['peer_tol']:9.0e}{q['peer_err_kappa']:10.1e}{q['peer_s']:9.3f}"
              f"{q['ratio']:9.3f}{'' if q['peer_reached_error'] else '*'}{target:>8}  {met}")


def pareto_plot(rows, path, title):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sets = [s for s in ("lattice", "jittered") if any(r["set"] == s for r in rows)]
    fig, axes = plt.subplots(1, len(sets), figsize=(6.2 * len(sets), 4.8), squeeze=False)
    style = {"project": ("o", "C3"), "slepc-defaults": ("s", "C0"), "arpack-si": ("^", "C1"),
             "arpack-pinned": ("v", "C2"), "lobpcg-pyamg": ("D", "C4"),
             "lobpcg-pyamg-arpack": ("P", "C5")}
    for ax, s in zip(axes[0], sets):
        for peer, (marker, colour) in style.items():
            pts = [r for r in rows if r["set"] == s and r["peer"] == peer and np.isfinite(r["total_s"])]
            if not pts:
                continue
            floor = pts[0]["error_floor"] / 10
            err = [max(r["err_kappa"], floor) if np.isfinite(r["err_kappa"]) else np.nan for r in pts]
            ax.plot(err, [r["total_s"] for r in pts], marker=marker, color=colour, ls="-" if peer != "project" else "",
                    ms=8 if peer == "project" else 6, label=peer)
            for r, e in zip(pts, err):
                ax.annotate(f"{r['tol']:.0e}", (e, r["total_s"]), textcoords="offset points", xytext=(4, 3), fontsize=7)
        ax.axvline(next(r["error_floor"] for r in rows if r["set"] == s), color="grey", lw=0.6, ls=":")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("relative error of κ (floored at the dotted line / 10)")
        ax.set_ylabel("seconds (median, incl. assembly)")
        N = next(r["N"] for r in rows if r["set"] == s)
        ax.set_title(f"{s}, N = {N}")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0],
                                 formatter_class=argparse.RawDescriptionHelpFormatter, epilog=__doc__)
    ap.add_argument("--dim", type=int, default=2, choices=(1, 2, 3))
    ap.add_argument("--n", type=int, default=None, help="cells per direction (default 300 in 2-D, 45 in 3-D, 90000 in 1-D)")
    ap.add_argument("--jitter", type=float, default=0.2, help="of the disordered set (default 0.2)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--kernel", default="wendland-c2")
    ap.add_argument("--h-over-dr", type=float, default=2.0)
    ap.add_argument("--tols", default="1e-4,1e-6,1e-8", help="tolerances of the peers")
    ap.add_argument("--project-tols", default="1e-6,1e-8", help="solve.tol of the project's rows (the error wanted)")
    ap.add_argument("--peers", default=",".join(PEERS), help=f"subset of {','.join(PEERS)}")
    ap.add_argument("--sets", default="lattice,jittered")
    ap.add_argument("--lobpcg-block", type=int, default=4, help="LOBPCG block size for λ_min")
    ap.add_argument("--reference", default="slepc", choices=("slepc", "project"),
                    help="the jittered set's reference: SLEPc at residual 1e-12 (default), or the project's "
                         "whole run at tol --reference-tol, certified by its own error estimates (N = 10⁶, "
                         "where SLEPc's λ_min at 1e-12 takes many minutes)")
    ap.add_argument("--reference-tol", type=float, default=1e-11, help="--reference project: its solve.tol")
    args = ap.parse_args()
    args.n = args.n or {1: 90000, 2: 300, 3: 45}[args.dim]
    args.tols = [float(t) for t in args.tols.split(",") if t]
    args.project_tols = [float(t) for t in args.project_tols.split(",") if t]
    args.peers = [p for p in args.peers.split(",") if p]
    unknown = set(args.peers) - set(PEERS)
    if unknown:
        ap.error(f"--peers: unknown {sorted(unknown)} (allowed: {', '.join(PEERS)})")
    comm = MPI.COMM_WORLD

    def say(msg):
        if comm.rank == 0:
            print(msg, flush=True)

    amg_peers = [p for p in args.peers if p.startswith("lobpcg-pyamg")]
    if amg_peers:
        try:
            import pyamg  # noqa: F401
        except ImportError as exc:
            say(f"{', '.join(amg_peers)} skipped: pyamg is not importable ({exc}); it is an optional benchmark "
                f"dependency: .venv/bin/pip install pyamg (5.0.x works with Debian 12's SciPy 1.10)")
            for p in amg_peers:
                args.peers.remove(p)

    stamp = _util.machine()
    base = f"peers-d{args.dim}-n{args.n}-r{comm.size}"
    args.progress = _util.out_path(base + "-progress.jsonl")
    if comm.rank == 0 and os.path.exists(args.progress):
        os.unlink(args.progress)
    rows = []
    for label in args.sets.split(","):
        jitter = 0.0 if label == "lattice" else args.jitter
        case = _util.make_case(args.dim, args.n, jitter, 1e-8, args.kernel, args.h_over_dr, name=label)
        rows += bench_set(comm, label, case, args, say)
    rat = ratios(rows)
    if comm.rank == 0:
        N = rows[0]["N"]
        header = (f"\npeers: d = {args.dim}, n = {args.n}, N = {N}, {args.kernel}, h/δr = {args.h_over_dr:g}, "
                  f"periodic, jitter {args.jitter} for the disordered set; {comm.size} rank(s) for the project and "
                  f"SLEPc, 1 for SciPy; medians of {args.repeats}; {stamp['date_utc']}, {stamp['host']}, "
                  f"{stamp['cpus']} cores")
        print_tables(rows, rat, header)
        _util.write_csv(_util.out_path(base + ".csv"), [{k: v for k, v in r.items() if k != "stages_s"} for r in rows])
        _util.write_csv(_util.out_path(base + "-ratios.csv"), rat)
        _util.write_json(_util.out_path(base + ".json"), {"args": vars(args), "machine": stamp, "ranks": comm.size,
                                                          "rows": rows, "ratios": rat})
        pareto_plot(rows, _util.out_path(base + ".png"),
                    f"time vs error of κ: d = {args.dim}, N = {N}, {comm.size} rank(s), {stamp['date_utc']}")
        print(f"\nwritten benchmarks/out/{base}.csv, {base}-ratios.csv, {base}.json, {base}.png")


if __name__ == "__main__":
    try:
        main()
    except Exception:  # one rank's error must not leave the others waiting forever
        import traceback

        traceback.print_exc()
        sys.stderr.flush()
        MPI.COMM_WORLD.Abort(1)
