"""The benchmark's files: CSV (one flat row per point) and JSON (the machine, the device,
the full parameter set, every point and the targets). Both are written atomically."""

from __future__ import annotations

import csv
import json
import math
import os
from pathlib import Path

from ..output import atomic_write
from .measure import PointResult, Stats
from .report import previous_in_series

SCHEMA = "vkparallax-bench/1"


def readable(tmp: Path) -> None:
    """Give a written temp file the permissions of a normal new file (mkstemp makes 0600)."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)


_STATS = ("median", "min", "max")
_QUALITY = (
    "uv_err_mean",
    "uv_err_p95",
    "uv_err_max",
    "depth_err_mean",
    "wrong_layer_share",
    "psnr",
    "pixels",
    "quality_size",
)

CSV_COLUMNS = (
    ["size", "width", "height", "material", "shape", "view", "mode", "method", "shading"]
    + ["step_mode"]
    + ["samples"]
    + ["step_size"]
    + [f"vk_{k}_{s}" for k in ("gpu", "wall", "host", "dispatch", "cpu") for s in _STATS]
    + ["frames", "cost_vs_coarser_step", "coverage"]
    + [("quality_" + q) for q in _QUALITY]
    + ["peer_status"]
    + [f"peer_wall_{s}" for s in _STATS]
    + ["peer_gpu_median", "peer_psnr_vs_vulkan", "peer_speedup"]
    + ["peer_cpu_median", "peer_cpu_speedup"]
    + ["reference_status", "reference_method"]
    + [f"reference_wall_{s}" for s in _STATS]
    + ["reference_psnr_vs_vulkan", "reference_speedup"]
)


def _st(s: Stats | None, field: str) -> float | None:
    return None if s is None else getattr(s, field)


def csv_row(r: PointResult, results: list[PointResult]) -> dict:
    p = r.point
    out: dict = {
        "size": p.size,
        "width": p.width,
        "height": p.height,
        "material": p.material,
        "shape": p.shape,
        "view": p.view,
        "mode": p.mode,
        "method": p.method,
        "shading": p.shading,
        "step_mode": p.step_mode,
        "samples": p.samples,
        "step_size": p.step_size,
    }
    for k in ("gpu", "wall", "host", "dispatch", "cpu"):
        for s in _STATS:
            out[f"vk_{k}_{s}"] = _st(getattr(r, f"vk_{k}"), s)
    out["frames"] = r.vk_wall.n if r.vk_wall else 0
    prev = previous_in_series(results, r)
    out["cost_vs_coarser_step"] = (
        r.vk_wall.median / prev.vk_wall.median if prev and prev.vk_wall and r.vk_wall else None
    )
    out["coverage"] = r.coverage
    for q in _QUALITY:
        out["quality_" + q] = (r.quality or {}).get(q)
    pe = r.peer
    out["peer_status"] = pe.get("status")
    for s in _STATS:
        out[f"peer_wall_{s}"] = _st(pe.get("wall"), s)
    out["peer_gpu_median"] = _st(pe.get("gpu"), "median")
    out["peer_psnr_vs_vulkan"] = pe.get("psnr_vs_vulkan")
    out["peer_speedup"] = pe.get("speedup")
    out["peer_cpu_median"] = _st(pe.get("cpu"), "median")
    out["peer_cpu_speedup"] = pe.get("cpu_speedup")
    rf = r.reference
    out["reference_status"] = rf.get("status")
    out["reference_method"] = rf.get("method")
    for s in _STATS:
        out[f"reference_wall_{s}"] = _st(rf.get("wall"), s)
    out["reference_psnr_vs_vulkan"] = rf.get("psnr_vs_vulkan")
    out["reference_speedup"] = rf.get("speedup")
    return out


def _cell(v: object) -> object:
    if v is None:
        return ""
    if isinstance(v, float):
        return "inf" if math.isinf(v) else "" if math.isnan(v) else f"{v:.6g}"
    return v


def write_csv(path: Path, results: list[PointResult]) -> None:
    def write(tmp: Path) -> None:
        with open(tmp, "w", newline="", encoding="utf-8") as f:
            w = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
            w.writeheader()
            for r in results:
                w.writerow({k: _cell(v) for k, v in csv_row(r, results).items()})
        readable(tmp)

    atomic_write(path, write)


def _jsonable(v: object) -> object:
    """Strict JSON: non-finite floats become the strings 'inf', '-inf' or null (NaN)."""
    if isinstance(v, float):
        if math.isnan(v):
            return None
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return v
    if isinstance(v, dict):
        return {str(k): _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_jsonable(x) for x in v]
    return v


def write_json(path: Path, doc: dict) -> None:
    text = json.dumps(_jsonable(doc), indent=2, allow_nan=False) + "\n"

    def write(tmp: Path) -> None:
        Path(tmp).write_text(text, encoding="utf-8")
        readable(tmp)

    atomic_write(path, write)
