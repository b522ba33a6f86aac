#!/usr/bin/env bash
# Runs OpenFOAM's cavity3d case (shared/bench/openfoam-cavity3d.sh) once more with the fields
# written at t = 0.2 s in ASCII, extracts the centre-line u_x(y) at x = z = 0.05 m (mean of the
# four cells around the line, blockMesh cell order i + n j + n² k) and prints the largest
# difference to the CSV written by `cargo run --release --example cfd_cavity3d_bench`.
#   usage: cavity3d_centreline.sh XDEM_CSV [WORKDIR] [N]
set -euo pipefail
csv=$1
work=${2:-/tmp/xdem-cfd-of-profile}
n=${3:-40}
bash /work/shared/bench/openfoam-cavity3d.sh "$work" "$n" >/dev/null
cd "$work"
sed -i 's/^writeInterval .*/writeInterval 0.2;/; s/^writeFormat .*/writeFormat     ascii;/' system/controlDict
set +u; . /usr/share/openfoam/etc/bashrc >/dev/null 2>&1 || true; set -u
rhoPimpleFoam > log.profile 2>&1
python3 - "$work/0.2/U" "$csv" "$n" <<'PY'
import re, sys
path, csv, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
text = open(path).read()
body = text[text.index('internalField'):]
count = int(re.search(r'nonuniform List<vector>\s*\n?(\d+)', body).group(1))
cells = re.findall(r'\(([-\d.eE+]+) ([-\d.eE+]+) ([-\d.eE+]+)\)', body)[:count]
ux = [float(c[0]) for c in cells]
lo, hi = n // 2 - 1, n // 2
openfoam = [sum(ux[i + n * j + n * n * k] for i in (lo, hi) for k in (lo, hi)) / 4 for j in range(n)]
xdem = [float(line.split(',')[1]) for line in open(csv).read().split('\n')[1:] if line]
print(f"max_abs_centreline_difference={max(abs(a - b) for a, b in zip(openfoam, xdem)):.6f}")
PY
