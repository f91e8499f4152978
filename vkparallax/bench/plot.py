"""The benchmark's figure: (left) frame time vs step size per method, log-2 step axis, the
GL peer dashed; (right) error vs frame time, the quality/cost frontier. matplotlib is an
optional extra: `write_plot` returns why it did not draw instead of failing."""

from __future__ import annotations

from pathlib import Path

from ..extras import ExtraMissing, require
from ..output import atomic_write
from .config import step_label
from .files import readable
from .measure import PointResult, median
from .report import series_key


def _label(key: tuple, multi: dict[str, bool]) -> str:
    mat, shape, view, w, h, mode, method = key
    parts = [method, f"{w}x{h}"]
    if multi["shape"]:
        parts.append(shape)
    if multi["view"]:
        parts.append(view)
    if multi["material"]:
        parts.append(mat)
    if multi["mode"]:
        parts.append(f"mode {mode}")
    return " ".join(parts)


def write_plot(path: Path, results: list[PointResult], title: str = "") -> str:
    """Draw the figure to `path` (PNG, atomically); returns '' or why nothing was drawn."""
    try:
        matplotlib = require("matplotlib", "the plot")
    except ExtraMissing as e:
        return str(e)
    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    done = [r for r in results if r.vk_wall is not None]
    series: dict[tuple, list[PointResult]] = {}
    flat: list[PointResult] = []
    for r in done:
        if r.point.samples is None:
            flat.append(r)
        else:
            series.setdefault(series_key(r.point), []).append(r)
    multi = {
        "view": len({r.point.view for r in done}) > 1,
        "shape": len({r.point.shape for r in done}) > 1,
        "material": len({r.point.material for r in done}) > 1,
        "mode": len({r.point.mode for r in done if r.point.samples is not None}) > 1,
    }

    fig, (ax_t, ax_q) = plt.subplots(1, 2, figsize=(13, 5.5))
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    all_steps: set[int] = set()
    has_peer = False
    for i, (key, pts) in enumerate(sorted(series.items(), key=lambda kv: str(kv[0]))):
        c = colours[i % len(colours)]
        pts.sort(key=lambda r: r.point.march_samples)
        x = [1.0 / r.point.march_samples for r in pts]
        all_steps.update(r.point.march_samples for r in pts)
        t = [median(r.vk_wall) for r in pts]
        lab = _label(key, multi)
        ax_t.plot(x, t, "o-", color=c, label=lab)
        peer = [
            (xx, r.peer["wall"].median) for xx, r in zip(x, pts, strict=True) if r.peer.get("wall")
        ]
        if peer:
            ax_t.plot(*zip(*peer, strict=True), "s--", color=c, alpha=0.5)
            has_peer = True
        q = [
            (median(r.vk_wall), r.quality["uv_err_mean"], r.point.samples)
            for r in pts
            if r.quality and r.quality.get("uv_err_mean") is not None
        ]
        if q:
            ax_q.plot(
                [a for a, _, _ in q], [max(b, 1e-3) for _, b, _ in q], "o-", color=c, label=lab
            )
            for a, b, n in q:
                ax_q.annotate(
                    step_label(n),
                    (a, max(b, 1e-3)),
                    fontsize=6,
                    xytext=(3, 3),
                    textcoords="offset points",
                )
    for r in flat:
        if r.quality and r.quality.get("uv_err_mean") is not None and r.vk_wall is not None:
            xy = (r.vk_wall.median, max(r.quality["uv_err_mean"], 1e-3))
            ax_q.plot(*xy, "kx", alpha=0.6)
            ax_q.annotate(
                f"m{r.point.mode} {r.point.size}",
                xy,
                fontsize=6,
                xytext=(3, -8),
                textcoords="offset points",
            )

    ax_t.set_xscale("log", base=2)
    ax_t.set_yscale("log")
    if all_steps:
        ticks = sorted(all_steps)
        ax_t.set_xticks([1.0 / n for n in ticks], [step_label(n) for n in ticks])
        ax_t.invert_xaxis()  # finer steps to the right
    ax_t.set_xlabel("step size (1/samples)" + ("" if not done else f", {done[0].point.step_mode}"))
    ax_t.set_ylabel("frame time, ms (wall median)")
    ax_t.set_title("frame time vs step size" + (" (dashed: GL peer)" if has_peer else ""))
    ax_t.grid(True, which="both", alpha=0.3)
    if series:
        ax_t.legend(fontsize=6, loc="upper left")
    ax_q.set_xscale("log")
    ax_q.set_yscale("log")
    from matplotlib.ticker import FormatStrFormatter

    for axis in (ax_t.yaxis, ax_q.xaxis, ax_q.yaxis):
        axis.set_major_formatter(FormatStrFormatter("%g"))
        axis.set_minor_formatter(FormatStrFormatter(""))
    ax_q.set_xlabel("frame time, ms (wall median)")
    ax_q.set_ylabel("uv error vs exact hit, height-map texels (mean)")
    ax_q.set_title("quality / cost frontier (x: no parallax)")
    ax_q.grid(True, which="both", alpha=0.3)
    if ax_q.get_legend_handles_labels()[0]:
        ax_q.legend(fontsize=6)
    else:
        ax_q.text(0.5, 0.5, "no quality measured", ha="center", transform=ax_q.transAxes)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()

    def save(tmp: Path) -> None:
        fig.savefig(tmp, format="png", dpi=110)
        readable(tmp)

    try:
        atomic_write(path, save)
    finally:
        plt.close(fig)
    return ""
