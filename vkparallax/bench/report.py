"""The terminal side of a benchmark: the table (printed row by row while the sweep runs),
what each halving of the step size costs and buys, the baselines' ratios and the targets."""

from __future__ import annotations

import math
import statistics

from .config import Point, step_label
from .measure import PEER_EQUAL_PSNR, PointResult, Stats, median
from .targets import Target

_COLUMNS = [
    # (header, width, align)
    ("size", 9, "<"),
    ("material", 8, "<"),
    ("shape", 8, "<"),
    ("view", 7, "<"),
    ("mode", 4, ">"),
    ("method", 10, "<"),
    ("step", 5, ">"),
    ("gpu ms (min-max)", 20, ">"),
    ("wall ms", 8, ">"),
    ("host", 5, ">"),
    ("cost", 5, ">"),
    ("uv err", 6, ">"),
    ("p95", 6, ">"),
    ("layer", 6, ">"),
    ("PSNR", 5, ">"),
    ("GL ms", 8, ">"),
    ("xGL", 5, ">"),
    ("=dB", 4, ">"),
    ("numpy ms", 8, ">"),
    ("xnp", 6, ">"),
]


def series_key(p: Point) -> tuple:
    """Everything but the step count: the points of one line on the plot (a pbr series is
    named method/pbr)."""
    method = p.method if p.shading == "lab" else f"{p.method}/{p.shading}"
    return (p.material, p.shape, p.view, p.width, p.height, p.mode, method)


def previous_in_series(results: list[PointResult], r: PointResult) -> PointResult | None:
    """The point of the same series with the next larger step (fewer samples)."""
    if r.point.samples is None:
        return None
    best = None
    for o in results:
        if o is r or o.point.samples is None or series_key(o.point) != series_key(r.point):
            continue
        if o.point.samples < r.point.samples and (
            best is None or o.point.samples > best.point.march_samples
        ):
            best = o
    return best


def _num(v: float | None, spec: str) -> str:
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return "-"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return format(v, spec)


def _ms(v: float | None) -> str:
    if v is None:
        return "-"
    return f"{v:.0f}" if v >= 1000 else f"{v:.1f}" if v >= 10 else f"{v:.2f}"


def _range(s: Stats | None) -> str:
    if s is None:
        return "-"
    return f"{_ms(s.median)} ({_ms(s.min)}-{_ms(s.max)})"


def header() -> str:
    head = " ".join(f"{h:{a}{w}}" for h, w, a in _COLUMNS)
    return head + "\n" + "-" * len(head)


def row(r: PointResult, results: list[PointResult]) -> str:
    """One table line for a point (cost: frame time over the next coarser step's)."""
    p, q = r.point, r.quality or {}
    prev = previous_in_series(results, r)
    cost = None
    if prev is not None and prev.vk_wall and r.vk_wall:
        cost = r.vk_wall.median / prev.vk_wall.median
    peer, ref = r.peer, r.reference
    pw = peer.get("wall")
    if peer.get("status") == "ok":
        gl_ms, gl_x, gl_db = (
            _ms(pw.median if pw else None),
            _num(peer.get("speedup"), ".2f"),
            (_num(peer.get("psnr_vs_vulkan"), ".0f")),
        )
    else:
        gl_ms, gl_x, gl_db = _short(peer.get("status", "-")), "", ""
    rw = ref.get("wall")
    if ref.get("status") == "ok":
        np_ms = _ms(rw.median if rw else None)
        np_x = _num(ref.get("speedup"), ".1f")
    else:
        np_ms, np_x = _short(ref.get("status", "-")), ""
    layer = q.get("wrong_layer_share")
    cells = [
        p.size,
        p.material[:8],
        p.shape[:8],
        p.view[:7],
        str(p.mode),
        series_key(p)[6][:10] if p.samples is not None else "-",
        step_label(p.samples),
        _range(r.vk_gpu),
        _ms(r.vk_wall.median if r.vk_wall else None),
        _num(r.vk_host.median if r.vk_host else None, ".2f"),
        "" if cost is None else f"x{cost:.2f}",
        _num(q.get("uv_err_mean"), ".2f"),
        _num(q.get("uv_err_p95"), ".2f"),
        "-" if layer is None else f"{100 * layer:.1f}%",
        _num(q.get("psnr"), ".1f"),
        gl_ms,
        gl_x,
        gl_db,
        np_ms,
        np_x,
    ]
    return " ".join(f"{c:{a}{w}}" for c, (_, w, a) in zip(cells, _COLUMNS, strict=True))


def _short(status: str) -> str:
    short = {"not installed": "n/inst", "off": "off", "interrupted": "stopped"}
    return short.get(status, status.split(" ")[0][:8])


def legend() -> str:
    return (
        "gpu: timestamp queries; wall: param write -> submit -> fence -> readback; host = "
        "wall - gpu; cost: frame time vs the next coarser step; uv err (mean, p95): distance "
        "to the exact hit in height-map texels; layer: hits on a later surface layer; PSNR: "
        "image vs the exact hit's (dB); GL: the moderngl fragment-shader peer (xGL = GL time / "
        "Vulkan time, > 1: Vulkan faster; =dB: its image vs Vulkan's); numpy: the reference "
        "renderer (xnp = its time / Vulkan time)."
    )


def halving_summary(results: list[PointResult]) -> list[str]:
    """Per series: what each halving of the step size costs (frame time) and buys (error)."""
    lines = []
    series: dict[tuple, list[PointResult]] = {}
    for r in results:
        if r.point.samples is not None and r.vk_wall is not None:
            series.setdefault(series_key(r.point), []).append(r)
    for key, pts in series.items():
        pts.sort(key=lambda r: r.point.march_samples)
        if len(pts) < 2:
            continue
        costs, errs = [], []
        for a, b in zip(pts, pts[1:], strict=False):
            costs.append(median(b.vk_wall) / median(a.vk_wall))
            ea = (a.quality or {}).get("uv_err_mean")
            eb = (b.quality or {}).get("uv_err_mean")
            if ea and eb is not None and ea > 0:
                errs.append(eb / ea)
        mat, shape, view, w, h, mode, method = key
        steps = " ".join(
            f"{step_label(r.point.samples)}:{_ms(median(r.vk_wall))}ms"
            + (
                f"/{r.quality['uv_err_mean']:.2f}tx"
                if r.quality and r.quality.get("uv_err_mean") is not None
                else ""
            )
            for r in pts
        )
        buy = f", uv error x{statistics.median(errs):.2f}" if errs else ""
        lines.append(
            f"  {w}x{h} {mat} {shape} {view} mode {mode} {method}: each halving costs "
            f"x{statistics.median(costs):.2f} frame time{buy}  [{steps}]"
        )
    return lines


def baseline_summary(results: list[PointResult]) -> list[str]:
    """Median ratios of the baselines over all points where they ran."""
    lines = []
    peer = [r for r in results if r.peer.get("status") == "ok" and r.peer.get("speedup")]
    if peer:
        sp = [r.peer["speedup"] for r in peer]
        psnr = [r.peer["psnr_vs_vulkan"] for r in peer]
        eq = sum(1 for r in peer if r.peer.get("equal_quality"))
        lines.append(
            f"  GL peer: GL time / Vulkan time = x{statistics.median(sp):.2f} (median of {len(sp)}"
            f" points, range x{min(sp):.2f}-x{max(sp):.2f}; > 1: Vulkan faster); images equal"
            f" (>= {PEER_EQUAL_PSNR:g} dB) at {eq}/{len(peer)} points, min PSNR {min(psnr):.1f} dB"
        )
    else:
        st = {r.peer["status"] for r in results} or {"off"}
        lines.append(f"  GL peer: {', '.join(sorted(st))}")
    ref = [r for r in results if r.reference.get("status") == "ok" and r.reference.get("wall")]
    if ref:
        sp = [r.reference["speedup"] for r in ref if r.reference.get("speedup")]
        if sp:
            lines.append(
                f"  numpy reference: numpy time / Vulkan time = x{statistics.median(sp):.1f} "
                f"(median of {len(sp)} points, range x{min(sp):.1f}-x{max(sp):.1f})"
            )
    else:
        st = {r.reference.get("status") for r in results} or {"off"}
        lines.append(f"  numpy reference: {', '.join(sorted(str(s) for s in st))}")
    return lines


def targets_table(targets: list[Target]) -> list[str]:
    if not targets:
        return []
    w = max(len(t.name) for t in targets)
    g = max(len(t.goal) for t in targets)
    return [f"  {t.verdict:4} {t.name:{w}}  {t.goal:{g}}  {t.measured}" for t in targets]
