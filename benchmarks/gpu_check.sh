#!/usr/bin/env bash
# The GPU check of the JAX code, as one command of at most 10 minutes on a machine with an NVIDIA GPU.
#
# That machine brings its own Python (3.12) with JAX (CUDA plugin), Flax, Optax, NumPy, tqdm, imageio and pytest,
# and reaches no package index; the code runs from src/ (no install, so the package's Python pin does not apply).
# The other packages the hot path imports travel as wheels in .whl/ (ignored by git), downloaded here beforehand:
#
#     benchmarks/gpu_check.sh --download     # once, on a machine that reaches the package index
#     OUT=/tmp/gpu benchmarks/gpu_check.sh   # there; each step's JSON lands in $OUT
#
# In one run, in this order: the versions and devices JAX sees; the update alone (DDPG, batch 256, 256x256,
# 1,000 gradient steps per jitted call) beside the large-matmul rate, on the GPU and on that machine's CPUs
# (JAX_PLATFORMS=cpu), the batch scaling on the GPU; the whole learner (env steps on the host, updates on the
# GPU); seeds vmapped in one process; and the learning test on InvertedPendulum-v5 on the GPU. A step that fails
# is reported and the next one runs; the exit code is the number of failed steps (99: the wheels did not install).
# The limits, the install's included, add up to 580 s: call it with a timeout of 600 s. They are sized for the GPU
# machine: on the 2-core development machine (PY=.venv/bin/python, no .whl/) the versions step passes and every
# other step runs past its limit, which the script then counts as failed.
set -uo pipefail
cd "$(dirname "$0")/.."
PY=${PY:-python3}
OUT=${OUT:-/tmp/gpu-check}
WHEELS=(gymnasium==1.4.0 farama-notifications==0.0.6 mujoco==4.0.1 mujoco-core==4.0.1 mujoco-studio==4.0.1
        glfw==2.11.1 PyOpenGL==3.1.10 tyro==1.0.17 docstring-parser==0.18.0 typeguard==4.7.0 tensorboardX==2.6.5)

if [[ "${1:-}" == "--download" ]]; then
    exec "$PY" -m pip download -q --no-deps --only-binary=:all: --python-version "${GPU_PYTHON:-3.12}" \
        --implementation cp --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 \
        --platform manylinux_2_17_x86_64 --platform manylinux2014_x86_64 -d .whl "${WHEELS[@]}"
fi

mkdir -p "$OUT"
if compgen -G ".whl/*.whl" > /dev/null; then
    timeout -k 5 60 "$PY" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade \
        --target /tmp/site .whl/*.whl || { echo "cannot install the wheels of .whl/"; exit 99; }
    export PYTHONPATH="/tmp/site:src${PYTHONPATH:+:$PYTHONPATH}"
else
    export PYTHONPATH="src${PYTHONPATH:+:$PYTHONPATH}"
fi
export PYTHONUNBUFFERED=1 MUJOCO_GL=disable  # nothing renders

failed=0
step() {  # step NAME LIMIT_S COMMAND...: run one step under a time limit, report its status and wall time
    local name=$1 limit=$2; shift 2
    local start=$SECONDS
    echo "== $name"
    timeout -k 5 "$limit" "$@"
    local rc=$?
    echo "== $name: rc $rc, $((SECONDS - start)) s"
    [[ $rc -eq 0 ]] || failed=$((failed + 1))
}

step versions 40 "$PY" -c "
import jax, flax, optax, numpy, gymnasium, mujoco
print('jax', jax.__version__, 'flax', flax.__version__, 'optax', optax.__version__, 'numpy', numpy.__version__,
      'gymnasium', gymnasium.__version__, 'mujoco', mujoco.__version__)
print('devices', jax.devices(), 'default backend', jax.default_backend())"
step update-gpu 90 "$PY" benchmarks/throughput.py --skip-learner --batch-scaling --out "$OUT/update-gpu.json"
step update-cpu 90 env JAX_PLATFORMS=cpu "$PY" benchmarks/throughput.py --skip-learner --out "$OUT/update-cpu.json"
step learner-gpu 100 "$PY" benchmarks/throughput.py --steps 10000 --out "$OUT/learner-gpu.json"
step vmapped-seeds-gpu 100 "$PY" benchmarks/vmapped_seeds.py --env Hopper-v5 --layouts 1x1 1x4 1x16 --steps 4000 \
    --out "$OUT/vmapped-seeds-gpu.json"
step learning-test-gpu 100 "$PY" -m pytest -q -p no:cacheprovider "tests/test_learning.py::test_ddpg_learns_inverted_pendulum"
echo "failed steps: $failed"
exit "$failed"
