"""Writes vkparallax/environment/dfg_data.py: the split-sum DFG table's 8-bit texels as the
package ships them (environment/dfg.py says why), integrated afresh by `computed_table`.

    python -m tools.checks.dfg_table

Run it after any change of environment/dfg.py's integration (tests/test_startup_caches.py fails
until then)."""

from __future__ import annotations

import base64
import textwrap
from pathlib import Path

from vkparallax.environment.dfg import DFG_SIZE, SAMPLES, computed_table

OUT = Path(__file__).resolve().parents[2] / "vkparallax" / "environment" / "dfg_data.py"


def source() -> str:
    """The text of dfg_data.py for the table integrated now."""
    text = base64.b64encode(computed_table().tobytes()).decode("ascii")
    lines = "\n".join(f'    "{ln}"' for ln in textwrap.wrap(text, 88))
    doc = (
        f"The split-sum DFG table as shipped: {DFG_SIZE}x{DFG_SIZE} texels of A, B, C in 8 bits\n"
        f"(rows roughness, columns n.v; {SAMPLES} Hammersley samples a texel), base64. Written\n"
        "by `python -m tools.checks.dfg_table`; do not edit (tests/test_startup_caches.py\n"
        "checks it)."
    )
    return f'"""{doc}"""\n\nTEXELS = (\n{lines}\n)\n'


def main() -> None:
    OUT.write_text(source())
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
