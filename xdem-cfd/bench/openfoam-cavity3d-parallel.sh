#!/usr/bin/env bash
# The gas-phase peer case of shared/bench/openfoam-cavity3d.sh on MPI ranks, decomposed by
# OpenFOAM's `simple` method (N 1 1) instead of `scotch`: the Debian package's decomposePar has
# only a dummy Scotch ("dummyScotchDecomp"), so the shared script's parallel run stops there.
# Same case otherwise. Prints steps= and seconds= (the master's ExecutionTime) last.
#   usage: openfoam-cavity3d-parallel.sh [WORKDIR] [CELLS_PER_SIDE] [MPI_RANKS]
set -euo pipefail
work=${1:-${TMPDIR:-/tmp}/xdem-peer-cavity3d}
n=${2:-40}
np=${3:-2}
src=/usr/share/doc/openfoam-examples/examples/compressible/rhoPimpleFoam/RAS/cavity
[ -d "$src" ] || { echo "install the peer first: apt-get install -y openfoam openfoam-examples" >&2; exit 2; }
rm -rf "$work"; cp -r "$src" "$work"; chmod -R u+w "$work"; cd "$work"
python3 - "$n" <<'PY'
import re, sys
n = sys.argv[1]
s = open('system/blockMeshDict').read()
s = s.replace('(20 20 1)', f'({n} {n} {n})')
for a, b in [('(0 0 0.1)', '(0 0 1)'), ('(1 0 0.1)', '(1 0 1)'), ('(1 1 0.1)', '(1 1 1)'), ('(0 1 0.1)', '(0 1 1)')]:
    s = s.replace(a, b)
# front and back become part of the fixed walls: a closed 3D box
s = re.sub(r'\(1 5 4 0\)\s*\);\s*\}\s*frontAndBack\s*\{\s*type empty;\s*faces\s*\(\s*\(0 3 2 1\)\s*\(4 5 6 7\)\s*\);\s*\}',
           '(1 5 4 0)\n            (0 3 2 1)\n            (4 5 6 7)\n        );\n    }', s)
open('system/blockMeshDict', 'w').write(s)
c = open('system/controlDict').read()
c = re.sub(r'endTime\s+1;', 'endTime 0.2;', c)
c = re.sub(r'writeInterval\s+0.1;', 'writeInterval 1;', c)
open('system/controlDict', 'w').write(c)
t = open('constant/turbulenceProperties').read()
open('constant/turbulenceProperties', 'w').write(t.replace('kOmegaSST', 'kEpsilon'))
PY
set +u; . /usr/share/openfoam/etc/bashrc >/dev/null 2>&1 || true; set -u
blockMesh > log.blockMesh 2>&1
cat > system/decomposeParDict <<DICT
FoamFile { version 2.0; format ascii; class dictionary; object decomposeParDict; }
numberOfSubdomains $np;
method simple;
simpleCoeffs { n ($np 1 1); delta 0.001; }
DICT
decomposePar > log.decomposePar 2>&1
OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 mpirun --oversubscribe -np "$np" rhoPimpleFoam -parallel > log.rhoPimpleFoam 2>&1
grep -c '^Time =' log.rhoPimpleFoam | sed 's/^/steps=/'
grep 'ExecutionTime' log.rhoPimpleFoam | tail -1 | awk '{print "seconds=" $3}'
