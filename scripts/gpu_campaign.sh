#!/usr/bin/env bash
# One GPU period of the training campaign (issue 22), on any machine with a CUDA GPU and the
# project's packages: resume STAGE from models/gpu/, train it for BUDGET_S seconds, evaluate its
# skill, and leave the new compact checkpoint + ledger row in $OUT (docs: README "Training on your
# own GPU"; python -m fullbody_grasp.pipeline.campaign --help).
#
#   OUT=/tmp/out bash scripts/gpu_campaign.sh STAGE BUDGET_S [--set k=v ...]
#
# STAGE: hand | body | fullbody | hoi1 | hoi2. Before training it
#   * unpacks carry/data.tar.xz (or $FBG_CARRY_DIR/data.tar.xz, where scripts/gpu_stage.py stages it) into results/gpu/ when results/gpu holds no data yet (the data stages'
#     outputs built on a CPU, packed by `python -m fullbody_grasp.pipeline.data_pack pack`; their
#     DATA_NOTE.txt and DATA_MANIFEST.json travel inside, and `campaign train` stops when the manifest is
#     not what this tree builds) and regenerates the body model
#     (seeded, prepare_body_model) for the HOI stages;
#   * unpacks models/gpu/warpcache*.tar.xz (committed) and carry/warpcache*.tar.xz into the warp kernel cache ($WARP_CACHE_PATH), so that
#     kernels compiled ahead (pipeline.kernel_cache aot) or by an earlier GPU call are loaded, not built.
# After it packs the kernel cache's CUDA binaries into $OUT/warpcache.tar.xz (for the next period).
# STORE_IN_PLACE=1 (your own GPU): the checkpoint and ledger row also go into models/gpu/ directly.
set -uo pipefail
cd "$(dirname "$0")/.."
export FBG_CALL_T0=${FBG_CALL_T0:-$(date +%s.%N)}
STAGE=${1:?usage: bash scripts/gpu_campaign.sh STAGE BUDGET_S [--set k=v ...]}
BUDGET=${2:?usage: bash scripts/gpu_campaign.sh STAGE BUDGET_S [--set k=v ...]}
shift 2
OUT=${OUT:-/tmp/out}; mkdir -p "$OUT"
export PYTHONPATH="$PWD/src${PYTHONPATH:+:$PYTHONPATH}" GIT_PYTHON_REFRESH=quiet PYTHONUNBUFFERED=1 FBG_NO_PROGRESS=1
export WARP_CACHE_PATH=${WARP_CACHE_PATH:-$HOME/.cache/fbg-warp}
mkdir -p "$WARP_CACHE_PATH"
stamp() { echo "=== $(date +%T) +$(python3 -c "import time,os;print(f'{time.time()-float(os.environ[\"FBG_CALL_T0\"]):.1f}')")s $*"; }
stamp "start: $STAGE, budget ${BUDGET}s, $(nvidia-smi --query-gpu=name --format=csv,noheader 2>/dev/null || echo 'no nvidia-smi')"
# a fresh checkout has no .pyc: byte-compile src/ on all cores while the archives below unpack (the
# training process would otherwise compile its ~140 modules one by one inside the cold start)
python3 -m compileall -q -j 0 src >/dev/null 2>&1 &
# carried files: carry/ in the checkout, or ~/gd/carry where scripts/gpu_stage.py's staging put them
CARRY=carry; [[ ! -f carry/data.tar.xz && -n "${FBG_CARRY_DIR:-}" && -d $FBG_CARRY_DIR ]] && CARRY=$FBG_CARRY_DIR
for a in models/gpu/warpcache*.tar.xz "$CARRY"/warpcache*.tar.xz; do
  [[ -f $a ]] && tar -xJf "$a" -C "$WARP_CACHE_PATH" && stamp "kernel cache unpacked: $a"
done
echo "kernel binaries in the cache: $(find "$WARP_CACHE_PATH" -name '*.cubin' -o -name '*.ptx' | wc -l)"
T0F=$(mktemp); touch "$T0F"   # cache files newer than this were compiled by this call
if [[ ! -d results/gpu/humanoid ]]; then
  [[ -f $CARRY/data.tar.xz ]] || { echo "results/gpu has no data and $CARRY/data.tar.xz is missing: build the data stages (snakemake results/gpu/humanoid) or carry them" >&2; exit 3; }
  mkdir -p results/gpu && tar -xJf "$CARRY/data.tar.xz" -C results/gpu && stamp "data unpacked: $CARRY/data.tar.xz"
fi
if [[ $STAGE == hoi* && ! -d results/gpu/body_model ]]; then   # the priors do not read it
  python3 stages/prepare_body_model.py --profile gpu >/tmp/body_model.log 2>&1 || { tail /tmp/body_model.log; exit 4; }
  stamp "body model regenerated"
fi
extra=(); [[ -n "${STORE_IN_PLACE:-}" ]] && extra=(--store-in-place)
# FBG_KERNELS_SINCE: train packs the kernels compiled so far into $OUT before its skill evaluation too
# (with the checkpoint and the row), so a call ended by the device's time limit mid-evaluation keeps them
FBG_KERNELS_SINCE=$T0F python3 -m fullbody_grasp.pipeline.campaign train --stage "$STAGE" --budget-s "$BUDGET" --out "$OUT" "${extra[@]}" "$@"
rc=$?
stamp "campaign train exit $rc"
# the binaries + metadata this call compiled (not the sources), for the next period (which also
# carries the archives this one unpacked)
python3 -m fullbody_grasp.pipeline.campaign pack-kernels --cache "$WARP_CACHE_PATH" --since "$T0F" --out "$OUT/warpcache.tar.xz"
stamp "done"
exit $rc
