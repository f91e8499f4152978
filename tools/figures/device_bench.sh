#!/usr/bin/env bash
# The device run (BENCHMARKS.md, "NVIDIA GPU" and "lavapipe on 16 cores"):
#
#   tools/figures/device_bench.sh fetch        # HERE (Debian 12, network): Mesa's lavapipe debs into .gl/lvp
#   tools/figures/device_bench.sh run [OUT]    # THERE (the GPU machine): everything below, into OUT
#   tools/figures/device_bench.sh run-gpu|run-cpu [OUT]   # step 1 only / step 2 only
#   tools/figures/device_bench.sh throughput [OUT]   # images to disk per second & start-up (below)
# PY and VKP name the interpreter and the command (default: the checkout's .venv; on a machine
# whose Python differs, e.g. PY=python3 VKP="python3 -m vkparallax" with carried wheels on
# PYTHONPATH); LVP_DEBS the folder of carried debs (default .gl/lvp).
#
# `run` does, each step skipped with a note when its driver is missing:
#   1. NVIDIA Vulkan + the GL peer through NVIDIA's EGL: the peer cases (mode 2, pom 8..32 and
#      8..128 at the default and the grazing camera, 1920x1080) with wall, CPU and GPU times; the
#      GPU split per frame: `gpu` = the whole command buffer (background fill, list making,
#      dispatch), `dispatch` = the march dispatch alone (its own timestamps; the figure to
#      report), GL draw from timer queries;
#      Before it, tools/figures/gpu_frames.py: the dispatch alone and the wall per frame with
#      render(out=) and render_view at 1920x1080 and 3840x2160. Both steps also run the race,
#      the tap ceiling and what the shapes and pbr cost (bench --race --ceiling --costs).
#   2. lavapipe (the carried Mesa 22.3.6, or the system's) on all CPUs: the same peer cases
#      against llvmpipe GL, and thread scaling LP_NUM_THREADS = 1, 2, 4, 8, 16;
#   The 16-core batch splits: tools/figures/batch_scaling.py --configs 1x16,4x4,16x1 (its docstring).
#   3. a summary table from the JSON files (tools/figures/device_bench.sh summary OUT reprints it).
# It needs the checkout's venv (`make venv`, or carry .venv) and, for step 2 without a system
# Mesa, .gl/lvp from `fetch` (ignored by git: carry it).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
VKP=${VKP:-.venv/bin/vkparallax}
LVP_DEBS=${LVP_DEBS:-.gl/lvp}
LVP_ROOT=${LVP_ROOT:-/tmp/lvp}
SIZE=${SIZE:-1920x1080}
REPEAT=${REPEAT:-15}

fetch() {
    # Debian 12's lavapipe and what it links that a bare GPU machine may lack.
    mkdir -p "$LVP_DEBS"
    (cd "$LVP_DEBS" && apt-get download mesa-vulkan-drivers libllvm15 libdrm2 libdrm-amdgpu1 \
        libxcb-dri3-0 libxcb-present0 libxcb-sync1 libxcb-xfixes0 libxcb-randr0 libxcb-shm0 \
        libxshmfence1 libwayland-client0 libx11-xcb1 libz3-4 libedit2 libxml2 libicu72 \
        libsensors5 libelf1 libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri libgbm1 \
        libglapi-mesa libwayland-server0 libxcb-xfixes0 libexpat1)
    ls -la "$LVP_DEBS"
}

lavapipe_env() {
    # Prints the env assignments that select lavapipe (and llvmpipe EGL for the GL peer).
    local sys=/usr/share/vulkan/icd.d/lvp_icd.x86_64.json
    if [ -f "$sys" ]; then
        echo "VK_DRIVER_FILES=$sys"
        echo "__EGL_VENDOR_LIBRARY_FILENAMES=/usr/share/glvnd/egl_vendor.d/50_mesa.json"
        return
    fi
    if ! ls "$LVP_DEBS"/*.deb >/dev/null 2>&1; then
        return 1
    fi
    mkdir -p "$LVP_ROOT"
    for d in "$LVP_DEBS"/*.deb; do dpkg -x "$d" "$LVP_ROOT"; done
    local lib="$LVP_ROOT/usr/lib/x86_64-linux-gnu"
    sed "s|/usr/lib/x86_64-linux-gnu|$lib|" \
        "$LVP_ROOT/usr/share/vulkan/icd.d/lvp_icd.x86_64.json" > "$LVP_ROOT/lvp_icd.json"
    local egl="$LVP_ROOT/usr/share/glvnd/egl_vendor.d/50_mesa.json"
    if [ -f "$egl" ]; then
        sed "s|libEGL_mesa.so.0|$lib/libEGL_mesa.so.0|" "$egl" > "$LVP_ROOT/50_mesa.json"
        echo "__EGL_VENDOR_LIBRARY_FILENAMES=$LVP_ROOT/50_mesa.json"
        echo "LIBGL_DRIVERS_PATH=$lib/dri"
    fi
    echo "VK_DRIVER_FILES=$LVP_ROOT/lvp_icd.json"
    echo "LD_LIBRARY_PATH=$lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
}

nvidia_env() {
    local icd
    for icd in /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json \
        /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json; do
        [ -f "$icd" ] && break
    done
    [ -f "$icd" ] || return 1
    echo "VK_DRIVER_FILES=$icd"
    local egl
    for egl in /usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json \
        /usr/share/glvnd/egl_vendor.d/10_nvidia.json; do
        [ -f "$egl" ] && { echo "__EGL_VENDOR_LIBRARY_FILENAMES=$egl"; break; }
    done
}

bench() {  # bench NAME ENVFILE DEVICE THREADS
    local name=$1 envfile=$2 device=$3 threads=$4
    mkdir -p "$OUT/$name"
    # A tiny sweep (the targets are what this run is for): one point, no quality/numpy.
    env $(cat "$envfile") $VKP bench --device "$device" --sizes 320x240 --steps 32 \
        --step-mode max --modes 3 --views default --repeat "$REPEAT" --warmup 3 \
        --no-quality --reference off --target-size "$SIZE" --threads "$threads" \
        --race --ceiling --costs --out "$OUT/$name" --no-progress 2>&1 | tee "$OUT/$name/bench.txt"
}

summary() {
    "$PY" - "$OUT" <<'EOF'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
for j in sorted(out.glob("*/bench.json")):
    doc = json.loads(j.read_text())
    dev = doc.get("device", {}).get("name", "?")
    print(f"\n== {j.parent.name}: {dev} (peer: {doc.get('peer', {}).get('renderer', '-')})")
    print(f"{'case':44} {'xGL wall':>8} {'xGL cpu':>8} {'xGL gpu':>8} {'VK gpu':>8} {'dispatch':>9} {'GL gpu':>8} {'PSNR':>6}")
    for t in doc.get("targets", []):
        d = t.get("detail", {})
        med = lambda k: (d.get(k) or {}).get("median") if isinstance(d.get(k), dict) else None
        f = lambda v, p=".2f": "-" if v is None else format(v, p)
        if t["name"].startswith("vs OpenGL peer"):
            print(f"{t['name'][16:60]:44} {f(t.get('value')):>8} {f(d.get('cpu_speedup')):>8} "
                  f"{f(d.get('gpu_speedup')):>8} {f(med('vulkan_gpu'), '.3f'):>8} "
                  f"{f(med('vulkan_dispatch'), '.3f'):>9} {f(med('peer_gpu'), '.3f'):>8} "
                  f"{f(d.get('psnr'), '.1f'):>6}")
        elif t["verdict"] in ("info", "PASS", "MISS"):
            print(f"  {t['verdict']:4} {t['name']}: {t['measured']}")
EOF
}

wall() {  # wall N CMD...: the median wall time (s) of N runs of CMD
    local n=$1
    shift
    "$PY" - "$n" "$@" <<'EOF'
import statistics, subprocess, sys
from vkparallax.bench.harness import interleaved
n, cmd = int(sys.argv[1]), sys.argv[2:]
def once():
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
ts = [t / 1e3 for t in interleaved({"cmd": once}, 0, n).values("cmd")]
print(f"{statistics.median(ts):.3f} s median of {n} (min {min(ts):.3f}): {' '.join(cmd)}")
EOF
}

throughput() {
    # Throughput and start-up: on the GPU mode 2 vs pom (the pair_pixels rule), the encoders one by one and on
    # thread pools, `render` 1080p and the pbr sphere as whole processes, batch 1080p / 4K PNG
    # and BMP images/s by workers (0 = the default split); then, where lavapipe is here,
    # LP_NUM_THREADS scaling of one 1080p frame and the lavapipe batch. Into OUT/throughput.txt.
    local log="$OUT/throughput.txt" tmp
    tmp=$(mktemp -d)
    : > "$log"
    say() { echo "== $*" | tee -a "$log"; }
    on() { case " ${STEPS:-mode2 encoders render batch batch4k startup lvp} " in *" $1 "*) return 0 ;; esac; return 1; }
    if [ "${GPU:-1}" = 1 ] && nvidia_env > "$OUT/nvidia.env"; then
        (
            export $(cat "$OUT/nvidia.env")
            if on mode2; then
            say "mode 2 vs pom (tools/figures/mode2_probe.py)"
            timeout 100 "$PY" -m tools.figures.mode2_probe 2>&1 | tee -a "$log" || true
            fi
            if on encoders; then
            say "encoders on one 1080p frame, then on thread pools (tools/figures/png_encoders.py)"
            timeout 120 "$PY" -m tools.figures.png_encoders --device gpu --repeat 5 --pool 1,4,8,16 \
                --json "$OUT/encoders.json" 2>&1 | tee -a "$log" || true
            fi
            if on render; then
            say "render 1920x1080, whole process"
            wall 7 $VKP render --size 1920x1080 -q -o "$tmp/r.png" 2>&1 | tee -a "$log" || true
            wall 5 $VKP render --size 1920x1080 -q -o "$tmp/r.bmp" 2>&1 | tee -a "$log" || true
            wall 5 "$PY" -c "import vkparallax.cli" 2>&1 | tee -a "$log" || true
            $VKP render --size 1920x1080 -v -o "$tmp/r.png" 2>&1 | tee -a "$log" || true
            say "render the pbr sphere 480x360, whole process"
            wall 5 $VKP render --shape sphere --shading pbr --environment studio \
                --size 480x360 -q -o "$tmp/s.png" 2>&1 | tee -a "$log" || true
            say "a Vulkan context alone, whole process (the exit's share)"
            wall 3 "$PY" -c "from vkparallax.vk.context import Context; Context('gpu').close()" \
                2>&1 | tee -a "$log" || true
            wall 3 "$PY" -c "import os; from vkparallax.vk.context import Context; Context('gpu').close(); os._exit(0)" \
                2>&1 | tee -a "$log" || true
            fi
            if on startup; then
            say "start-up steps, GPU (tools/figures/startup.py; the second run has warm caches)"
            timeout 60 "$PY" -m tools.figures.startup --device gpu --runs 3 --cold 2>&1 | tee -a "$log" || true
            timeout 60 "$PY" -m tools.figures.startup --device gpu --runs 3 2>&1 | tee -a "$log" || true
            timeout 60 "$PY" -m tools.figures.startup --device gpu --runs 3 2>&1 | tee -a "$log" || true
            ls -la "${VKPARALLAX_CACHE:-$HOME/.cache/vkparallax}/pipelines" 2>&1 | tee -a "$log" || true
            fi
            if on pcache; then
            say "the pipeline cache's share: NVIDIA's own disk cache off (__GL_SHADER_DISK_CACHE=0), ours off / on"
            for ours in 0 1; do
                __GL_SHADER_DISK_CACHE=0 VKPARALLAX_PIPELINE_CACHE=$ours timeout 60 "$PY" -m tools.figures.startup \
                    --device gpu --runs 1 >/dev/null 2>&1 || true  # fills what is on
                echo "VKPARALLAX_PIPELINE_CACHE=$ours:" | tee -a "$log"
                __GL_SHADER_DISK_CACHE=0 VKPARALLAX_PIPELINE_CACHE=$ours timeout 60 "$PY" -m tools.figures.startup \
                    --device gpu --runs 3 2>&1 | grep -E "kernels|first frame|whole" | tee -a "$log" || true
            done
            fi
            if on batchfmt; then
            say "batch 1080p at the default split: PNG fast vs the old Pillow level 6 vs BMP"
            timeout 200 "$PY" -m tools.figures.batch_scaling --device gpu --configs 0x1 --jobs 160 \
                --rounds 1 --formats png,png@6,bmp 2>&1 | tee -a "$log" || true
            fi
            if on batch; then
            say "batch 1080p by workers (0 = default) on the GPU (tools/figures/batch_scaling.py)"
            timeout 200 "$PY" -m tools.figures.batch_scaling --device gpu \
                --configs "${GPU_CONFIGS:-0x1,1x1,4x1,16x1}" --jobs "${JOBS:-160}" \
                --rounds "${ROUNDS:-2}" --formats png,bmp --json "$OUT/batch_gpu.json" 2>&1 \
                | tee -a "$log" || true
            fi
            if on batch4k; then
            say "batch 4K by workers on the GPU"
            timeout 80 "$PY" -m tools.figures.batch_scaling --device gpu \
                --configs "${GPU4K_CONFIGS:-0x1,16x1}" --jobs 96 --rounds 1 --size 3840x2160 \
                --formats png --json "$OUT/batch_gpu4k.json" 2>&1 | tee -a "$log" || true
            fi
        )
    else
        say "no NVIDIA Vulkan ICD found (or GPU=0): the GPU steps skipped"
    fi
    if on lvp && lavapipe_env > "$OUT/lavapipe.env"; then
        (
            export $(cat "$OUT/lavapipe.env")
            say "lavapipe: start-up steps (tools/figures/startup.py, warm)"
            timeout 60 "$PY" -m tools.figures.startup --device cpu --runs 1 >/dev/null 2>&1 || true
            timeout 90 "$PY" -m tools.figures.startup --device cpu --runs 3 2>&1 | tee -a "$log" || true
            say "lavapipe: one 1080p frame by LP_NUM_THREADS (tools/figures/thread_scaling.py)"
            timeout 120 "$PY" -m tools.figures.thread_scaling --threads 1,2,4,8,16 2>&1 \
                | tee -a "$log" || true
            say "lavapipe: batch 1080p PNG / BMP, default (0) vs 1x16"
            timeout 200 "$PY" -m tools.figures.batch_scaling --device cpu --configs 0x1,1x16 --jobs 64 \
                --rounds 1 --formats png,bmp 2>&1 | tee -a "$log" || true
        )
    else
        say "lavapipe not here (not in STEPS, or no debs): its steps skipped"
    fi
    rm -rf "$tmp"
}

case "${1:-}" in
fetch) fetch ;;
throughput)
    OUT=${2:-device-bench}
    mkdir -p "$OUT"
    throughput
    ;;
summary) OUT=${2:-device-bench}; summary ;;
run | run-gpu | run-cpu)
    OUT=${2:-device-bench}
    mkdir -p "$OUT"
    nproc > "$OUT/nproc.txt"
    (nvidia-smi || true) > "$OUT/nvidia-smi.txt" 2>&1
    if [ "$1" = run-cpu ]; then
        :
    elif nvidia_env > "$OUT/nvidia.env"; then
        # the dispatch alone and render(out=) / render_view wall at 1080p and 4K
        env $(cat "$OUT/nvidia.env") "$PY" -m tools.figures.gpu_frames --device gpu \
            --sizes 1920x1080,3840x2160 --json "$OUT/gpu_frames.json" | tee "$OUT/gpu_frames.txt"
        bench nvidia "$OUT/nvidia.env" gpu off
    else
        echo "no NVIDIA Vulkan ICD found: skipping the GPU run" | tee "$OUT/nvidia.txt"
    fi
    if [ "$1" = run-gpu ]; then
        :
    elif lavapipe_env > "$OUT/lavapipe.env"; then
        n=$(nproc)
        threads=$("$PY" -c "n=$n; print(','.join(str(1 << k) for k in range(n.bit_length()) if 1 << k <= n) + ('' if n & (n - 1) == 0 else f',{n}'))")
        bench lavapipe "$OUT/lavapipe.env" cpu "$threads"
    else
        echo "no lavapipe (run 'tools/figures/device_bench.sh fetch' on a Debian 12 machine and carry .gl/lvp)" \
            | tee "$OUT/lavapipe.txt"
    fi
    summary | tee "$OUT/summary.txt"
    ;;
*)
    sed -n '2,20p' "$0"
    exit 2
    ;;
esac
