#!/usr/bin/env bash
# The retrieval table of the README: one row per setting, one column per development set
# (SHREC'11-simplified, shrec07-dev at 2,000 faces, TOSCA at full resolution and at 2,000
# faces), each cell `shape-client evaluate DATASET --local [--faces 2000] ROW-FLAGS`, printed
# as "DCG (NN)". Packed sets are unpacked with ../shared/data/unpack; a set that is absent
# gets "n/a". Usage: [SHAPE_TABLE_ROWS="1 2"] [SHAPE_TABLE_COLUMNS="1 2"]
# bench/retrieval_table.sh [extra evaluate flags...]
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
client="${SHAPE_CLIENT:-$here/build/client/shape-client}"
shared="$here/../shared/data"
unpack() { [ -x "$shared/unpack" ] && "$shared/unpack" "$1" 2>/dev/null || true; }
s11="$shared/shrec11-simplified"
s07="$(unpack shrec07-dev)"
tosca="$(unpack tosca-hires)"
columns=("$s11|" "$s07|--faces 2000" "$tosca|" "$tosca|--faces 2000")
rows=(
  "defaults|"
  "no re-ranking (no local scaling, no diffusion)|--local-scale 0 --diffuse 0"
  "the paper's method (SGWS + ISPM, 128 words)|--vocab 128 --spectrum 0 --geodesic 0 --local-scale 0 --diffuse 0"
  "the Python baseline's setting (128 words)|--vocab 128 --levels 0 --coding hard --R 2 --spectrum 0 --geodesic 0 --local-scale 0 --diffuse 0"
  "the earlier defaults (no geodesic channel, the spectrum channel at a descriptor channel's weight)|--geodesic 0 --global-weight 1"
  "geodesic channel over 60 terms|--geodesic 60"
  "each global channel at a descriptor channel's weight|--global-weight 1"
  "without the spectrum channel (the geodesic channel alone)|--spectrum 0"
  "without either global channel|--spectrum 0 --geodesic 0"
  "SGWS fused with SIHKS, 128 words per channel|--descriptor sgws+sihks --vocab 128"
  "SGWS fused with SIHKS, 128 words per channel, no local scaling|--descriptor sgws+sihks --vocab 128 --local-scale 0"
  "SGWS fused with SIHKS, 256 words per channel|--descriptor sgws+sihks"
  "query expansion instead of diffusion, no global channel, no local scaling|--spectrum 0 --geodesic 0 --local-scale 0 --diffuse 0 --expand 1"
  "spectrum channel over 40 eigenvalues|--spectrum 40"
  "diffusion over 50 nearest|--diffuse-pool 50"
  "diffusion with 5 neighbours|--diffuse 5"
  "k from each mesh's edge lengths (wavelength of 5 edges) instead of 12 % of its vertices|--k-fraction 0 --edges-per-wavelength 5"
  "128 words|--vocab 128"
  "512 words|--vocab 512"
  "without local scaling|--local-scale 0"
  "local scaling by the 10th nearest|--local-scale 10"
  "local scaling by the 40th nearest|--local-scale 40"
  "no diffusion (local scaling only)|--diffuse 0"
  "diffusion's alpha 0.5|--diffuse-alpha 0.5"
  "diffusion's alpha 0.8|--diffuse-alpha 0.8"
)
# SHAPE_TABLE_ROWS="3 4" prints only those rows (1-based), e.g. to add rows to a table;
# SHAPE_TABLE_COLUMNS="1 2 4" computes only those columns (the others print "—").
selected="${SHAPE_TABLE_ROWS:-$(seq -s ' ' 1 ${#rows[@]})}"
columns_selected=" ${SHAPE_TABLE_COLUMNS:-1 2 3 4} "
echo "| setting | flags | SHREC'11 | shrec07-dev, 2,000 faces | TOSCA, full | TOSCA, 2,000 faces |"
echo "|---|---|---|---|---|---|"
for i in $selected; do
  r="${rows[$((i - 1))]}"
  name="${r%%|*}"
  flags="${r#*|}"
  line="| $name | \`${flags:-(none)}\` |"
  for j in "${!columns[@]}"; do
    c="${columns[$j]}"
    if [[ "$columns_selected" != *" $((j + 1)) "* ]]; then
      line="$line — |"
      continue
    fi
    data="${c%%|*}"
    extra="${c#*|}"
    if [ -z "$data" ] || [ ! -d "$data" ]; then
      line="$line n/a |"
      continue
    fi
    # shellcheck disable=SC2086
    cell=$("$client" evaluate "$data" --local $extra $flags "$@" --json 2>/dev/null |
      python3 -c 'import json,sys; j=json.load(sys.stdin); print("%.4f (%.3f)" % (j["DCG"], j["NN"]))')
    line="$line $cell |"
  done
  echo "$line"
done
