#!/usr/bin/env bash
# sph_slepc: set up on first use, then run.
#   ./run.sh CASE.yaml [-n RANKS] [-- PETSC_OPTIONS...]   run a case under mpiexec (2 ranks by default)
#   ./run.sh series CASE.yaml [-n RANKS] [--resume] [--on-error skip] [...]   a run per snapshot file
#   ./run.sh test [PYTEST_ARGS...]                        the test suite, serial and with 2 ranks
#   ./run.sh theory --dim D --n N --kernel NAME --h-over-dr H [--json]
#   ./run.sh compare A.h5 B.h5 [...] [--labels a,b] [--output STEM]    overlays and a table of several results
#   ./run.sh stress [--quick] [--output DIR]              the stress suite (table in results/stress/)
#   ./run.sh paper [--quick] [--output DIR]               the paper's §4 on 2 ranks: results/paper/paper-study.md
#   ./run.sh python ARGS...                               the environment's Python (benchmarks, scripts)
# Set-up (idempotent, skipped when done): Debian's PETSc/SLEPc/mpi4py and OpenBLAS, a virtual
# environment .venv beside this script made from Debian's Python with the system site packages,
# and this package installed into it (editable) with its test extras.
set -euo pipefail

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
venv="$here/.venv"
system_python=/usr/bin/python3
debian_packages=(python3-petsc4py python3-slepc4py python3-mpi4py python3-venv python3-numpy
                 python3-scipy python3-h5py python3-yaml python3-matplotlib libopenblas0 openmpi-bin)
# What Debian does not package: from PyPI. (The package itself is installed --no-deps: pip does
# not recognise Debian's h5py build as "h5py" and would fetch a second one.)
pypi_packages=("meshio>=5" "pytest>=7" "pytest-timeout>=2")

say() { printf 'run.sh: %s\n' "$*" >&2; }
die() { say "$*"; exit 2; }

install_system_packages() {
    local missing="" p
    for p in "${debian_packages[@]}"; do
        dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing="$missing $p"
    done
    [ -z "$missing" ] && return 0
    command -v apt-get >/dev/null || die "PETSc/SLEPc are missing and this is not Debian: see README, 'Other machines'"
    local sudo=""
    [ "$(id -u)" -eq 0 ] || sudo=sudo
    say "installing Debian packages: $missing"
    $sudo apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends $missing >/dev/null
}

find_petsc() {
    # PETSC_DIR / SLEPC_DIR of Debian's real-scalar build, whatever its version (or the user's own)
    if [ -z "${PETSC_DIR:-}" ]; then
        PETSC_DIR=$(ls -d /usr/lib/petscdir/petsc*/*-real 2>/dev/null | sort -V | tail -n 1)
        [ -n "$PETSC_DIR" ] || die "no PETSc found in /usr/lib/petscdir; set PETSC_DIR"
    fi
    if [ -z "${SLEPC_DIR:-}" ]; then
        SLEPC_DIR=$(ls -d /usr/lib/slepcdir/slepc*/*-real 2>/dev/null | sort -V | tail -n 1)
        [ -n "$SLEPC_DIR" ] || die "no SLEPc found in /usr/lib/slepcdir; set SLEPC_DIR"
    fi
    export PETSC_DIR SLEPC_DIR
}

make_venv() {
    [ -x "$venv/bin/python" ] || "$system_python" -m venv --system-site-packages "$venv"
    # Debian's petsc4py/slepc4py live under PETSC_DIR/SLEPC_DIR: put them on the venv's path.
    local site
    site=$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
    printf '%s\n' "$PETSC_DIR/lib/python3/dist-packages" "$SLEPC_DIR/lib/python3/dist-packages" \
        > "$site/sph_slepc_petsc_paths.pth"
    local want stamp="$venv/.sph_slepc-installed"
    want=$(cat "$here/pyproject.toml" "$here/run.sh" | sha256sum | cut -c1-16)
    if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
        say "installing sph_slepc into $venv"
        "$venv/bin/python" -m pip install -q --disable-pip-version-check "${pypi_packages[@]}"
        "$venv/bin/python" -m pip install -q --disable-pip-version-check --no-build-isolation --no-deps \
            -e "$here"
        echo "$want" > "$stamp"
    fi
}

setup() {
    install_system_packages
    find_petsc
    make_venv
    export PATH="$venv/bin:$PATH"
    # Open MPI: allow root, more ranks than cores, and containers without ptrace (CMA)
    if [ "$(id -u)" -eq 0 ]; then
        export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    fi
    export OMPI_MCA_rmaps_base_oversubscribe=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
    # one BLAS thread per MPI rank
    export OMP_NUM_THREADS=${OMP_NUM_THREADS:-1} OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
}

run_tests() {
    cd "$here"
    # the suite stops at once if petsc4py, slepc4py or mpi4py cannot be imported (tests/conftest.py),
    # instead of skipping the solver tests and passing
    export SPH_SLEPC_REQUIRE_SOLVERS=1
    say "tests, serial"
    python -m pytest -q "$@"
    say "tests, mpiexec -n 2 (rank 1's output in $here/.pytest-rank1.log)"
    local status=0
    mpiexec -n 2 bash -c 'if [ "${OMPI_COMM_WORLD_RANK:-0}" = 0 ]; then exec "$@"; else exec "$@" > "'"$here"'/.pytest-rank1.log" 2>&1; fi' \
        _ python -m pytest -q -p no:cacheprovider --color=no "$@" || status=$?
    if [ "$status" -ne 0 ]; then
        say "the 2-rank run failed; rank 1 said:"
        tail -n 60 "$here/.pytest-rank1.log" >&2 || true
    fi
    return "$status"
}

run_case() {
    local command=() ranks=2
    if [ "$1" = series ]; then command=(series); shift; fi
    local case=$1
    shift
    local petsc=()
    while [ $# -gt 0 ]; do
        case "$1" in
            -n) [ $# -ge 2 ] || die "-n needs a number of ranks"; ranks=$2; shift 2 ;;
            --) shift; petsc=("$@"); break ;;
            *) petsc+=("$1"); shift ;;
        esac
    done
    [[ "$ranks" =~ ^[1-9][0-9]*$ ]] || die "-n: a positive number of ranks, not '$ranks'"
    run_mpi "$ranks" python -m sph_slepc "${command[@]}" "$case" "${petsc[@]}"
}

run_mpi() {
    # Open MPI's own banner after a rank's non-zero exit ("Primary job terminated normally, but 1
    # process returned...") is switched off: the program has said why in one line.  A status the
    # program does not give (a rank killed, e.g. out of memory) is named here instead.
    local ranks=$1 status=0
    shift
    OMPI_MCA_orte_execute_quiet=1 mpiexec -n "$ranks" "$@" || status=$?
    case "$status" in
        0|1|2|130) ;;
        *) if [ "$status" -gt 128 ]; then
               say "a rank was ended by signal $((status - 128)) (9: killed, often out of memory: see --dry-run)"
           else
               say "mpiexec ended with status $status"
           fi ;;
    esac
    exit "$status"
}

[ $# -ge 1 ] || { sed -n '2,10p' "$0" | sed 's/^# \{0,1\}//'; exit 2; }
setup
case "$1" in
    test) shift; run_tests "$@" ;;
    theory|compare|stress) exec python -m sph_slepc "$@" ;;
    paper) run_mpi 2 python -m sph_slepc "$@" ;;
    python) shift; exec python "$@" ;;
    setup) ;;
    series) [ -f "${2:-}" ] || die "${2:-}: no such case file (usage: ./run.sh series CASE.yaml [-n RANKS] [options])"
            run_case "$@" ;;
    *) [ -f "$1" ] || die "$1: no such case file (usage: ./run.sh CASE.yaml [-n RANKS] [-- PETSc options])"
       run_case "$@" ;;
esac
