"""The methods frontier: error against the exact hit vs frame time, for every marching method
at several quality settings, per built-in material and view (BENCHMARKS.md, "Methods
frontier"; docs/methods.md).

Per (material, view) group every point is timed in interleaved rounds (each round renders
every point once, so a load change on this shared machine hits all of them alike), after a
warm-up that JIT-compiles each pipeline variant and builds the cone map. Per frame: the GPU
time from the timestamp queries, the wall time of render(), and the CPU time of the process
(getrusage: lavapipe's worker threads included), the measure docs/performance.md uses
because it stays comparable while other work shares the machine. Quality: one render_hits
per point against the numpy exact hit (reference.hit_metrics): uv error in height-map texels
(mean, p95), share of hits that skipped a wall (wrong layer).

    python -m tools.figures.frontier                   # 800x600, all materials, 2 views
    python -m tools.figures.frontier --quick           # 320x240, 2 materials
    ... --json frontier.json --plot docs/frontier.png --markdown frontier.md
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from vkparallax.bench.harness import frame_case, interleaved
from vkparallax.bench.system import machine, machine_line
from vkparallax.reference import hit_metrics, render
from vkparallax.scene import Scene
from vkparallax.textures import builtin_names, load_material

if TYPE_CHECKING:
    from vkparallax.render import Renderer

VIEWS = {
    # as vkparallax/bench/config.py's presets of the same names
    "steep": {"eye": (0.0, 1.3, 0.0), "target": (0.0, 0.0, 0.0), "fov": 45.0},
    "grazing": {"eye": (0.0, 0.25, 1.3), "target": (0.0, 0.0, -0.4), "fov": 30.0},
}
"""steep: straight down (the bench's 'down', ~20 degrees from the normal on average);
grazing: the bench's 'grazing' (~75 degrees)."""

SAMPLES = (8, 16, 32, 64, 128, 256)


def points(quick: bool) -> list[tuple[str, dict]]:
    """(method, scene changes) of every point; the default quality is max 32, refine 5."""
    out: list[tuple[str, dict]] = [("bump", {"mode": 2})]  # no march: the floor of every time
    samples = SAMPLES[:5] if quick else SAMPLES
    for n in samples:
        for method in ("pom", "steep"):
            out.append((method, {"max_samples": n, "min_samples": min(8, n)}))
    for n in samples[:4]:
        for method in ("relief", "secant"):
            out.append((method, {"max_samples": n, "min_samples": min(8, n), "refine_steps": 5}))
    for n in samples[:3]:  # cheaper refinement (lavapipe runs all its steps for every lane)
        for method in ("relief", "secant"):
            out.append((method, {"max_samples": n, "min_samples": min(8, n), "refine_steps": 2}))
    out.append(("offset", {}))
    out.append(("cone", {}))
    out.append(("exact", {}))
    return out


@dataclass
class Result:
    material: str
    view: str
    method: str
    max_samples: int | None
    refine_steps: int | None
    cpu_ms: float
    gpu_ms: float | None
    wall_ms: float
    uv_err_mean: float
    uv_err_p95: float
    wrong_layer: float
    psnr: float


def measure(
    renderer: Renderer,
    material_name: str,
    view: str,
    size: tuple[int, int],
    repeat: int,
    quick: bool,
) -> list[Result]:
    m = load_material(material_name)
    base = Scene(width=size[0], height=size[1], **VIEWS[view])
    pts = [(meth, ch, base.replace(method=meth if meth != "bump" else "pom", **ch))
           for meth, ch in points(quick)]  # fmt: skip
    # two warm-up rounds (JIT every variant, cone map), then `repeat` interleaved rounds
    cases = {i: frame_case(renderer, s, m) for i, (_, _, s) in enumerate(pts)}
    rounds = interleaved(cases, 2, repeat)
    exact = render(base.replace(mode=3), m, method="exact", progress=False)
    out = []
    for i, (meth, ch, s) in enumerate(pts):
        hits = renderer.render_hits(s, m)
        q = hit_metrics(hits, exact, m)
        out.append(
            Result(
                material=material_name,
                view=view,
                method=meth,
                max_samples=ch.get("max_samples")
                if meth in ("pom", "steep", "relief", "secant")
                else None,
                refine_steps=ch.get("refine_steps"),
                cpu_ms=rounds.must(i, "cpu"),
                gpu_ms=rounds.median(i, "gpu"),
                wall_ms=rounds.must(i, "wall"),
                uv_err_mean=q.uv_err_mean,
                uv_err_p95=q.uv_err_p95,
                wrong_layer=q.wrong_layer_share,
                psnr=q.psnr,
            )
        )
        print(
            f"{material_name:8s} {view:8s} {meth:7s} {str(out[-1].max_samples):>4s} "
            f"cpu {out[-1].cpu_ms:7.1f} ms  wall {out[-1].wall_ms:6.1f} ms  "
            f"err {q.uv_err_mean:8.4f} p95 {q.uv_err_p95:8.3f} skip {q.wrong_layer_share:.4f}",
            flush=True,
        )
    return out


def _label(r: dict) -> str:
    if r["method"] in ("relief", "secant"):
        return f"{r['method']}@{r['max_samples']}/{r['refine_steps']}"
    if r["method"] in ("pom", "steep"):
        return f"{r['method']}@{r['max_samples']}"
    return r["method"]


def goal(results: list[dict]) -> list[dict]:
    """Per (material, view): pom@128's error and time, and every point that reaches that error
    (mean uv error <= pom@128's) in <= 1/4 of its frame time (CPU ms, and wall ms)."""
    out = []
    groups = sorted({(r["material"], r["view"]) for r in results})
    for mat, view in groups:
        g = [r for r in results if r["material"] == mat and r["view"] == view]
        ref = next(r for r in g if r["method"] == "pom" and r["max_samples"] == 128)
        bump = next(r for r in g if r["method"] == "bump")
        best = []
        for r in g:
            if r["method"] == "bump" or r["uv_err_mean"] > ref["uv_err_mean"]:
                continue
            best.append(
                dict(
                    point=_label(r),
                    cpu_ratio=r["cpu_ms"] / ref["cpu_ms"],
                    wall_ratio=r["wall_ms"] / ref["wall_ms"],
                    march_ratio=(r["cpu_ms"] - bump["cpu_ms"])
                    / max(ref["cpu_ms"] - bump["cpu_ms"], 1e-9),
                    err=r["uv_err_mean"],
                )
            )
        best.sort(key=lambda b: b["cpu_ratio"])
        out.append(
            dict(material=mat, view=view, pom128_err=ref["uv_err_mean"],
                 pom128_cpu=ref["cpu_ms"], bump_cpu=bump["cpu_ms"], reaching=best)
        )  # fmt: skip
    return out


def markdown(doc: dict) -> str:
    """The tables of BENCHMARKS.md's "Methods frontier" section: the 1/4 goal per group, and
    every method at the spec's default quality (8..32 samples, 5 refine steps)."""
    rows = doc["results"]
    groups = sorted({(r["material"], r["view"]) for r in rows}, key=lambda g: (g[1], g[0]))

    def find(g: list[dict], method: str, n: int | None = None, refine: int | None = None):
        for r in g:
            if r["method"] == method and (n is None or r["max_samples"] == n):
                if refine is None or r["refine_steps"] == refine:
                    return r
        return None

    out = [
        "| material, view | bump only | pom@128 | 1/4 of it | fastest point with error <= "
        "pom@128's | its time vs pom@128 | goal |",
        "|---|---|---|---|---|---|---|",
    ]
    for mat, view in groups:
        g = [r for r in rows if r["material"] == mat and r["view"] == view]
        ref, bump = find(g, "pom", 128), find(g, "bump")
        ok = [r for r in g if r["method"] != "bump" and r["uv_err_mean"] <= ref["uv_err_mean"]
              and r is not ref]  # fmt: skip
        best = min(ok, key=lambda r: r["cpu_ms"]) if ok else None
        quarter = ref["cpu_ms"] / 4
        verdict = (
            "met"
            if best and best["cpu_ms"] <= quarter
            else ("unreachable: bump alone is over 1/4" if bump["cpu_ms"] > quarter else "missed")
        )
        out.append(
            f"| {mat}, {view} | {bump['cpu_ms']:.1f} ms | {ref['cpu_ms']:.1f} ms, "
            f"{ref['uv_err_mean']:.3f} tx | {quarter:.1f} ms | "
            + (f"{_label(best)}: {best['cpu_ms']:.1f} ms, {best['uv_err_mean']:.4f} tx | "
               f"{best['cpu_ms'] / ref['cpu_ms']:.2f}x (march only "
               f"{(best['cpu_ms'] - bump['cpu_ms']) / (ref['cpu_ms'] - bump['cpu_ms']):.2f}x)"
               if best else "none | -")
            + f" | {verdict} |"
        )  # fmt: skip
    out += [
        "",
        "At the spec's default quality (8..32 samples, 5 refine steps): CPU ms / mean uv error "
        "in texels / share of pixels that skipped a wall.",
        "",
        "| material, view | bump only | offset | steep | pom (default) | relief | secant | "
        "cone | exact |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for mat, view in groups:
        g = [r for r in rows if r["material"] == mat and r["view"] == view]
        cells = []
        for method, n, refine in (("bump", None, None), ("offset", None, None),
                                  ("steep", 32, None), ("pom", 32, None), ("relief", 32, 5),
                                  ("secant", 32, 5), ("cone", None, None),
                                  ("exact", None, None)):  # fmt: skip
            r = find(g, method, n, refine)
            cells.append(
                f"{r['cpu_ms']:.1f} / {r['uv_err_mean']:.3f} / {r['wrong_layer']:.1%}" if r else "-"
            )
        out.append(f"| {mat}, {view} | " + " | ".join(cells) + " |")
    return "\n".join(out)


def plot(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    groups = sorted({(r["material"], r["view"]) for r in results})
    mats = sorted({g[0] for g in groups})
    views = sorted({g[1] for g in groups})
    fig, axes = plt.subplots(len(views), len(mats), figsize=(4.2 * len(mats), 3.6 * len(views)),
                             squeeze=False)  # fmt: skip
    style = {
        "pom": ("C0", "o-"), "steep": ("C1", "v-"), "relief": ("C2", "s-"),
        "secant": ("C3", "D-"), "offset": ("C4", "*"), "cone": ("C5", "P"), "exact": ("C6", "X"),
    }  # fmt: skip
    for mat, view in groups:
        ax = axes[views.index(view)][mats.index(mat)]
        g = [r for r in results if r["material"] == mat and r["view"] == view]
        bump = next(r for r in g if r["method"] == "bump")
        for meth, (c, mk) in style.items():
            for refine in (None, 5, 2):
                rs = sorted(
                    (r for r in g if r["method"] == meth and r["refine_steps"] == refine),
                    key=lambda r: r["max_samples"] or 0,
                )
                if not rs:
                    continue
                label = meth if refine in (None, 5) else f"{meth} (refine 2)"
                ax.plot([r["cpu_ms"] for r in rs], [max(r["uv_err_mean"], 1e-4) for r in rs],
                        mk if refine != 2 else mk[0] + "--", color=c, label=label,
                        ms=7 if len(rs) == 1 else 4, mfc="none" if refine == 2 else c)  # fmt: skip
        ref = next(r for r in g if r["method"] == "pom" and r["max_samples"] == 128)
        ax.axhline(max(ref["uv_err_mean"], 1e-4), color="grey", lw=0.8, ls=":")
        ax.axvline(ref["cpu_ms"] / 4, color="grey", lw=0.8, ls="--")
        ax.axvline(bump["cpu_ms"], color="k", lw=0.6, ls="-.")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.xaxis.set_major_formatter(matplotlib.ticker.ScalarFormatter())
        ax.set_xticks(
            [t for t in (10, 20, 30, 50, 100, 200, 300, 500) if t < 2 * bump["cpu_ms"] * 30]
        )
        ax.set_title(f"{mat}, {view}", fontsize=10)
        ax.set_xlabel("frame CPU ms (lavapipe)")
        ax.set_ylabel("mean uv error vs exact (texels)")
        ax.grid(True, which="both", lw=0.3, alpha=0.5)
    axes[0][0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Methods frontier (lavapipe). Dotted: pom@128's error; dashed: 1/4 of its "
                 "frame time; dash-dot: bump mapping alone (no march). cone and exact are "
                 "exact (< 1e-3 texel): drawn at 1e-4", fontsize=9)  # fmt: skip
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true")
    p.add_argument("--size", default=None, help="WxH (default 800x600, --quick 320x240)")
    p.add_argument("--materials", default=None, help="comma list (default: every built-in)")
    p.add_argument("--views", default="steep,grazing")
    p.add_argument("--repeat", type=int, default=None)
    p.add_argument("--device", default="auto")
    p.add_argument("--json", type=Path, default=None)
    p.add_argument("--plot", type=Path, default=None)
    p.add_argument("--replot", type=Path, default=None, help="only plot this JSON's results")
    p.add_argument("--markdown", action="store_true", help="print the BENCHMARKS.md tables")
    args = p.parse_args(argv)
    if args.replot:
        doc = json.loads(args.replot.read_text())
        if args.plot:
            plot(doc["results"], args.plot)
        if args.markdown:
            print(markdown(doc))
        return 0
    size = tuple(int(v) for v in (args.size or ("320x240" if args.quick else "800x600")).split("x"))
    mats = args.materials.split(",") if args.materials else (
        builtin_names()[:2] if args.quick else builtin_names())  # fmt: skip
    repeat = args.repeat or (3 if args.quick else 7)
    from vkparallax.render import Renderer

    results: list[Result] = []
    with Renderer(args.device) as r:
        device = r.device_name
        print(machine_line(device), flush=True)
        for mat in mats:
            for view in args.views.split(","):
                results += measure(r, mat, view, size, repeat, args.quick)
    rows = [asdict(x) for x in results]
    doc = {"device": device, "machine": machine(device), "size": list(size), "repeat": repeat,
           "results": rows, "goal": goal(rows)}  # fmt: skip
    for g in doc["goal"]:
        first = g["reaching"][0] if g["reaching"] else None
        reach = f"{first['point']} at {first['cpu_ratio']:.2f}x" if first else "none"
        print(f"{g['material']:8s} {g['view']:8s} pom@128 err {g['pom128_err']:.4f} "
              f"cpu {g['pom128_cpu']:.1f} ms; fastest reaching it: {reach}")  # fmt: skip
    if args.json:
        args.json.write_text(json.dumps(doc, indent=1))
    if args.plot:
        plot(rows, args.plot)
    if args.markdown:
        print(markdown(doc))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
