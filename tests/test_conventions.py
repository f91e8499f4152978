"""The conventions of Unix tools on every command (docs/cli.md): no flag matched by a prefix
of its name, status on stderr and results on stdout, -q/-v everywhere, `-o -` for image
output, "did you mean" for a mistyped flag or value, CI exit codes from compare and bench,
one error prefix, the accepted extensions in the error, help texts that state the real
default."""

from __future__ import annotations

import argparse
import io
import re
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from vkparallax import output
from vkparallax.cli import SUBCOMMANDS, build_parser, main
from vkparallax.errors import UsageError
from vkparallax.imageio import write

SMALL = ["--size", "40x30"]


def _subparsers() -> dict[str, argparse.ArgumentParser]:
    p = build_parser()
    sub = next(a for a in p._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def _one_error(capsys, argv: list[str], code: int = 2) -> str:
    assert main(argv) == code
    got = capsys.readouterr()
    lines = got.err.strip().splitlines()
    assert len(lines) == 1, got.err
    assert got.out == ""
    return lines[0]


# -- 1. no prefix matching --------------------------------------------------------------------
def test_every_parser_refuses_abbreviations():
    parsers = _subparsers()
    assert set(parsers) == set(SUBCOMMANDS)
    assert build_parser().allow_abbrev is False
    assert all(sp.allow_abbrev is False for sp in parsers.values())


REQUIRED = {"render": ["-o", "x.png"], "animate": ["-o", "x.mp4"], "compare": ["a", "b"]}
REQUIRED.update(bake=["in.png"], batch=["-o", "out"], preview=["bricks", "-o", "x.png"])


def test_no_prefix_of_any_flag_is_taken_for_it():
    """Every long flag of every subcommand, shortened by one letter (where that is not a flag
    itself), is left unrecognized -- never read as the flag it abbreviates."""
    checked = 0
    for name, sp in _subparsers().items():
        flags = {s for a in sp._actions for s in a.option_strings}
        for flag in sorted(f for f in flags if f.startswith("--")):
            prefix = flag[:-1]
            if len(prefix) < 4 or prefix in flags:
                continue
            args, extras = sp.parse_known_args([*REQUIRED.get(name, []), prefix, "1"])
            assert prefix in extras, (name, prefix)
            checked += 1
    assert checked > 100


def test_shading_is_not_shading_normal(capsys):
    """`render --shading pbr` is never `--shading-normal pbr`: an unknown flag until a
    --shading flag exists, then that flag."""
    sp = _subparsers()["render"]
    if "--shading" in {s for a in sp._actions for s in a.option_strings}:
        assert sp.parse_args(["-o", "x.png", "--shading", "pbr"]).shading_normal is None
    else:
        line = _one_error(capsys, ["render", "-o", "x.png", "--shading", "pbr"])
        assert "unrecognized arguments: --shading pbr" in line


@pytest.mark.parametrize(
    "argv, unknown",
    [
        (["render", "-o", "x.png", "--mat", "bricks"], "--mat"),
        (["bake", "in.png", "--no-wr"], "--no-wr"),
        (["bench", "--quic"], "--quic"),
    ],
)
def test_a_prefix_of_a_flag_is_an_unknown_flag(tmp_path, capsys, monkeypatch, argv, unknown):
    monkeypatch.chdir(tmp_path)
    line = _one_error(capsys, argv)
    assert f"unrecognized arguments: {unknown}" in line, line
    assert list(tmp_path.iterdir()) == []


# -- 5. did you mean ---------------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, want",
    [
        (["render", "-o", "x.png", "--materail", "bricks"], "did you mean --material?"),
        (["render", "-o", "x.png", "--method", "pomm"], "did you mean 'pom'?"),
        (["render", "-o", "x.png", "--material", "brick"], "did you mean 'bricks'?"),
        (["render", "-o", "x.png", "--sahdows=hard"], "did you mean --shadows?"),
        (["bench", "--step-mode", "fixd"], "did you mean 'fixed'?"),
        (["rendr", "-o", "x.png"], "did you mean 'render'?"),
    ],
)
def test_did_you_mean(tmp_path, capsys, monkeypatch, argv, want):
    monkeypatch.chdir(tmp_path)
    line = _one_error(capsys, argv)
    assert want in line, line
    assert not (tmp_path / "x.png").exists()


def test_nothing_close_suggests_nothing(capsys):
    line = _one_error(capsys, ["render", "-o", "x.png", "--zzzzqq"])
    assert "did you mean" not in line


# -- 7. one error prefix ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "argv, code",
    [
        (["render"], 2),  # argparse: a required flag
        (["render", "-o", "x.png", "--fov", "0"], 2),  # the Scene's check
        (["render", "-o", "x.png", "--mode", "7"], 2),  # argparse: a choice
        (["compare", "no-a.png", "no-b.png"], 1),
        (["bake", "no-such.png"], 1),
        (["materials", "--json", "--bogus"], 2),
        (["bench", "--repeat", "0"], 2),
    ],
)
def test_every_error_has_one_prefix(tmp_path, capsys, monkeypatch, argv, code):
    monkeypatch.chdir(tmp_path)
    line = _one_error(capsys, argv, code)
    assert line.startswith("vkparallax: error: "), line
    assert line.count("vkparallax") == 1 and "error: error" not in line, line


def test_a_bug_has_the_same_prefix(capsys, monkeypatch):
    from vkparallax.cli import devices

    def boom(args):
        raise RuntimeError("vkparallax: boom")

    monkeypatch.setattr(devices, "run", boom)
    line = _one_error(capsys, ["devices"], 1)
    assert line.startswith("vkparallax: error: internal error: RuntimeError: boom"), line


def test_q_does_not_outlive_its_command(tmp_path, capsys):
    assert main(["render", "-q", "-o", str(tmp_path / "a.png"), *SMALL]) == 0
    from vkparallax import status

    assert status.level() == 1


# -- 2, 3. status on stderr, -q and -v on every command ----------------------------------------
def test_every_command_takes_q_and_v():
    for name, sp in _subparsers().items():
        flags = {s for a in sp._actions for s in a.option_strings}
        assert {"-q", "--quiet", "-v", "--verbose"} <= flags, name
        text = sp.format_help()
        assert "stdout" in text and "stderr" in text, (
            f"{name} --help does not say where output goes"
        )


def test_render_status_goes_to_stderr_and_q_silences_it(tmp_path, capsys):
    out = tmp_path / "a.png"
    assert main(["render", "-o", str(out), *SMALL]) == 0
    got = capsys.readouterr()
    assert got.out == "" and got.err.strip() == f"wrote {out}"
    assert main(["render", "-q", "-o", str(out), *SMALL]) == 0
    got = capsys.readouterr()
    assert got.out == "" and got.err == ""
    assert main(["render", "-v", "-o", str(out), *SMALL]) == 0
    err = capsys.readouterr().err
    assert re.search(r"device .*llvmpipe|device .*\(--device auto\)", err), err
    assert re.search(r"rendered 1 image\(s\) of 40x30 .* in \d+\.\d+ s", err), err
    assert main(["materials", "-v"]) == 0
    assert re.search(r"^materials: exit 0 after \d+\.\d+ s$", capsys.readouterr().err, re.M)


def test_results_go_to_stdout_status_to_stderr(tmp_path, capsys):
    a = tmp_path / "a.png"
    assert main(["render", "-q", "-o", str(a), *SMALL]) == 0
    capsys.readouterr()
    assert main(["compare", str(a), str(a), "--diff", str(tmp_path / "d.png")]) == 0
    got = capsys.readouterr()
    assert "PSNR       inf dB" in got.out and "wrote" not in got.out
    assert "wrote" in got.err and "d.png" in got.err
    assert main(["compare", "-q", str(a), str(a)]) == 0  # -q keeps the result
    assert "PSNR" in capsys.readouterr().out
    assert main(["materials"]) == 0
    got = capsys.readouterr()
    assert "bricks" in got.out and got.err == ""
    h = tmp_path / "h.png"
    Image.fromarray(np.tile(np.arange(16, dtype=np.uint8) * 16, (16, 1))).save(h)
    assert main(["bake", str(h), "-o", str(tmp_path / "nh.png")]) == 0
    got = capsys.readouterr()
    assert got.out == "" and "wrote" in got.err and "bake: read " in got.err


def test_devices_list_goes_to_stdout(capsys):
    assert main(["devices"]) == 0
    got = capsys.readouterr()
    assert "auto -> " in got.out and got.err == ""


# -- 4. -o - ------------------------------------------------------------------------------------
def test_render_to_stdout_is_the_png_of_the_file(tmp_path, capsysbinary):
    f = tmp_path / "a.png"
    assert main(["render", "-o", str(f), *SMALL, "--mode", "2"]) == 0
    capsysbinary.readouterr()
    assert main(["render", "-o", "-", *SMALL, "--mode", "2"]) == 0
    got = capsysbinary.readouterr()
    assert got.out[:8] == b"\x89PNG\r\n\x1a\n"
    assert got.out == f.read_bytes()
    assert got.err == b""  # and nothing else: no 'wrote' line for stdout
    assert Image.open(io.BytesIO(got.out)).size == (40, 30)
    assert list(tmp_path.iterdir()) == [f]


@pytest.mark.parametrize(
    "argv",
    [
        ["render", "-o", "-", *SMALL],
        ["bake", "h.png", "-o", "-"],
        ["compare", "a", "b", "--diff", "-"],
    ],
)
def test_an_image_is_not_written_to_a_terminal(tmp_path, monkeypatch, capsys, argv):
    monkeypatch.chdir(tmp_path)
    Image.fromarray(np.zeros((8, 8), np.uint8)).save(tmp_path / "h.png")
    monkeypatch.setattr("sys.stdout.isatty", lambda: True)
    line = _one_error(capsys, argv)
    assert "stdout is a terminal" in line, line


def test_bake_and_compare_write_images_to_stdout(tmp_path, capsysbinary):
    h = tmp_path / "h.png"
    Image.fromarray(np.tile(np.arange(16, dtype=np.uint8) * 16, (16, 1))).save(h)
    assert main(["bake", "-q", str(h), "-o", str(tmp_path / "nh.png")]) == 0
    assert main(["bake", "-q", str(h), "-o", "-"]) == 0
    got = capsysbinary.readouterr()
    assert got.out == (tmp_path / "nh.png").read_bytes()
    b = tmp_path / "b.png"
    Image.fromarray(np.zeros((16, 16, 4), np.uint8)).save(b)
    assert main(["compare", str(b), str(b), "--diff", str(tmp_path / "d.png")]) == 0
    capsysbinary.readouterr()
    assert main(["compare", str(b), str(b), "--diff", "-"]) == 0
    got = capsysbinary.readouterr()
    assert got.out == (tmp_path / "d.png").read_bytes()
    assert b"PSNR" in got.err  # the figures moved to stderr


# -- 6. CI exit codes ----------------------------------------------------------------------------
@pytest.fixture()
def pair(tmp_path):
    a = np.full((20, 20, 4), 100, np.uint8)
    a[..., 3] = 255
    b = a.copy()
    b[5, 5, 0] = 140  # one channel of one pixel off by 40
    pa, pb = tmp_path / "a.png", tmp_path / "b.png"
    Image.fromarray(a).save(pa)
    Image.fromarray(b).save(pb)
    return str(pa), str(pb)


@pytest.mark.parametrize(
    "gate, code",
    [
        ([], 0),
        (["--max-diff", "39"], 1),
        (["--max-diff", "40"], 0),
        (["--fail-under-psnr", "60"], 1),
        (["--fail-under-psnr", "40"], 0),
        (["--fail-under-psnr", "40", "--max-diff", "10"], 1),
    ],
)
def test_compare_gates(pair, capsys, gate, code):
    assert main(["compare", *pair, *gate]) == code
    got = capsys.readouterr()
    assert "PSNR" in got.out
    assert ("images differ" in got.err) == (code == 1)


def test_compare_identical_images_pass_any_gate(pair, capsys):
    a = pair[0]
    assert main(["compare", a, a, "--fail-under-psnr", "1000", "--max-diff", "0"]) == 0


def test_compare_that_cannot_compare_is_an_error_not_a_difference(pair, tmp_path, capsys):
    big = tmp_path / "big.png"
    Image.fromarray(np.zeros((8, 9, 4), np.uint8)).save(big)
    line = _one_error(capsys, ["compare", pair[0], str(big), "--max-diff", "0"], 2)
    assert line.startswith("vkparallax: error: ") and "same size" in line
    line = _one_error(capsys, ["compare", pair[0], str(tmp_path / "no.png"), "--max-diff", "0"], 1)
    assert line.startswith("vkparallax: error: ") and "no such file" in line


def _fake_targets(monkeypatch, verdicts: list[bool]) -> None:
    from vkparallax.bench import sweep
    from vkparallax.bench.targets import Target

    def measure(*args, **kwargs):
        return [Target(f"target {k}", "goal", "measured", 1.0, ok) for k, ok in enumerate(verdicts)]

    monkeypatch.setattr(sweep, "measure_targets", measure)


BENCH = ["bench", "--sizes", "32x24", "--steps", "4", "--repeat", "1", "--warmup", "0"]
BENCH += ["--methods", "pom", "--modes", "3", "--views", "default", "--no-peer"]
BENCH += ["--no-reference", "--no-quality", "--threads", "off", "--no-progress"]


@pytest.mark.parametrize("verdicts, code", [([True, True], 0), ([True, False], 1)])
def test_bench_check_exits_1_on_a_miss(tmp_path, monkeypatch, capsys, verdicts, code):
    _fake_targets(monkeypatch, verdicts)
    argv = [*BENCH, "--target-size", "32x24"]
    assert main([*argv, "--out", str(tmp_path / "b"), "--check", "-q"]) == code
    got = capsys.readouterr()
    assert "targets:" in got.out and "gpu ms" in got.out
    missed = [ln for ln in got.err.splitlines() if "MISS" in ln]
    assert [("target 1" in ln) for ln in missed] == ([True] if code else [])
    # without --check a MISS is reported, not an exit code
    assert main([*argv, "--out", str(tmp_path / "c"), "-q"]) == 0


def test_bench_sizes_alone_does_not_time_the_target_size(tmp_path, monkeypatch, capsys):
    asked: list = []

    from vkparallax.bench import sweep

    monkeypatch.setattr(sweep, "measure_targets", lambda *a, **k: asked.append(a) or [])
    assert main([*BENCH, "--out", str(tmp_path / "b")]) == 0
    assert asked == []  # --sizes narrowed the sweep: no 1920x1080 targets unasked
    assert "targets are measured" not in capsys.readouterr().err
    assert main([*BENCH, "--out", str(tmp_path / "c"), "--targets"]) == 0
    assert len(asked) == 1 and asked[0][2] == (1920, 1080)
    assert "the targets are measured at 1920x1080" in capsys.readouterr().err


# -- 8. the accepted extensions --------------------------------------------------------------------
def test_an_unknown_extension_lists_the_accepted_ones(tmp_path, capsys):
    line = _one_error(capsys, ["render", "-o", str(tmp_path / "x.tiff"), *SMALL])
    assert "expected an image name ending in one of " + write.accepted_extensions() in line
    for ext in write.IMAGE_FORMATS:
        assert ext in line
    assert list(tmp_path.iterdir()) == []


def test_every_accepted_extension_writes(tmp_path, capsys):
    img = np.zeros((4, 4, 4), np.uint8)
    for ext, fmt in write.IMAGE_FORMATS.items():
        p = tmp_path / f"x{ext}"
        if ext in write.HDR_SUFFIXES:  # a render's linear radiance, not an 8-bit image
            with pytest.raises(UsageError, match="linear radiance"):
                output.save_image(img, p)
            assert not p.exists()
            continue
        output.save_image(img, p)
        with Image.open(p) as im:
            assert im.format == fmt


# -- 9. help texts state the real default ---------------------------------------------------
def test_help_defaults_are_true():
    for name, sp in _subparsers().items():
        text = " ".join(sp.format_help().split())
        assert "(default: True)" not in text and "(default: False)" not in text, name
        for a in sp._actions:
            if isinstance(a, argparse.BooleanOptionalAction) and isinstance(a.default, bool):
                on, off = a.option_strings[0], a.option_strings[-1]
                assert f"(default: {on if a.default else off})" in text, (name, on)
            if a.nargs == 0 and a.help and "(default:" in a.help and a.default is not None:
                # a switch's own words about its default agree with argparse's default
                assert not re.search(r"\(default: (True|False)\)", a.help), (name, a.help)


def test_bake_no_wrap_help_says_wrapping_is_the_default():
    text = " ".join(_subparsers()["bake"].format_help().split())
    m = re.search(r"--no-wrap (.*?)--", text)
    assert m and "(default: the map tiles)" in m.group(1), text
    assert _subparsers()["bake"].parse_args(["x.png"]).wrap is True


def test_outputs_table_is_the_one_image_outputs_use():
    assert write.image_format(Path("a.PNG")) == "PNG"
    assert write.image_format(Path("-")) == "PNG"
