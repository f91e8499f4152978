"""Caption templates take the documented fields and plain, bounded format specs only: a huge
width was an internal error, and an attribute lookup ({mode.__class__.__mro__}) was
evaluated. Now each is one line and exit 2, and the documented templates still work."""

from __future__ import annotations

import pytest

from vkparallax.animate.captions import MAX_PRECISION, MAX_WIDTH, fill_template
from vkparallax.animate.timeline import Timeline, check_template
from vkparallax.cli import main
from vkparallax.errors import UsageError
from vkparallax.scene import Scene

BAD = [
    ("{frame:>9999999}", "width over"),
    ("{ms:.999f}", "precision over"),
    ("{mode.__class__.__mro__}", "plain field name"),
    ("{method.__class__}", "plain field name"),
    ("{eye[0]}", "plain field name"),
    ("{0}", "plain field name"),
    ("{}", "plain field name"),
    ("{frame!r}", "conversions"),
    ("{frame:{frames}}", "plain format spec"),
    ("{frame:>5x5}", "plain format spec"),
    ("{method:d}", "method"),
    ("{nope}", "unknown field {nope}"),
    ("{frame", "braces"),
]


@pytest.mark.parametrize("template, needle", BAD)
def test_a_bad_template_is_one_usage_error(template, needle):
    with pytest.raises(UsageError) as e:
        check_template(template)
    msg = str(e.value)
    assert needle in msg and "\n" not in msg and "--caption" in msg, msg


@pytest.mark.parametrize("template", ["{frame:>9999999}", "{mode.__class__.__mro__}"])
def test_the_command_exits_2_with_one_line(tmp_path, capsys, template):
    argv = ["animate", "-o", str(tmp_path / "x"), "--frames", "2", "--size", "32x24"]
    assert main([*argv, "--caption", template]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "internal error" not in err[0] and "mro" not in err[0][-40:], err
    assert not (tmp_path / "x").exists()


def test_documented_templates_still_fill():
    tl = Timeline.still(Scene(), 3, 10.0, "{frame:03d}/{frames} {time:.2f}s {method:>6} {ms:.1f}")
    assert tl.caption(2, 4.25) == "002/3 0.20s    pom 4.2"
    assert tl.caption(1) == "001/3 0.10s    pom -"
    wide = f"{{frame:*^{MAX_WIDTH}}} {{time:.{MAX_PRECISION}f}}"
    assert len(fill_template(wide, {"frame": 1, "time": 0.5})) == MAX_WIDTH + 3 + MAX_PRECISION
    assert fill_template("{{literal}} {mode}", {"mode": 2}) == "{literal} 2"
