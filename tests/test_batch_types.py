"""The batch package's declared types hold at run time too. A clip's joiner (batch.join.Joiner)
is the `clips.Join` protocol that Clip and the scheduler are typed against -- declared at the
clip so that clips and join do not import each other (tests/test_imports.py) -- member by
member, with the protocol's signatures; and the types that batch/ names only for a checker
(`if TYPE_CHECKING:`) are the ones the values really are."""

from __future__ import annotations

import inspect

from vkparallax import Scene
from vkparallax.animate.sink import Encoding
from vkparallax.animate.timeline import Timeline, TimelinePart
from vkparallax.batch.clips import Clip, Join
from vkparallax.batch.items import MaterialSpec
from vkparallax.batch.join import Joiner


def _clip(tmp_path) -> Clip:
    clip = Clip(
        index=0,
        name="spin",
        output="spin.png",
        path=tmp_path / "spin.png",
        kind="apng",
        timeline=Timeline.still(Scene(width=8, height=6), 3, 10.0),
        encoding=Encoding(),
        material=MaterialSpec(material="bricks"),
        backend="reference",
        inputs=(),
        params="",
    )
    clip.make_temp()
    return clip


def _members(cls: type) -> dict[str, object]:
    return {n: v for n, v in vars(cls).items() if not n.startswith("_")}


def test_the_protocol_has_what_the_scheduler_uses():
    assert set(_members(Join)) == {"position", "running", "ok", "error", "add", "cancel", "wait"}


def test_a_joiner_is_a_join(tmp_path):
    clip = _clip(tmp_path)
    joiner = Joiner(clip)
    try:
        assert isinstance(joiner, Join)
        for name, want in _members(Join).items():
            if inspect.isfunction(want):
                got = inspect.signature(getattr(Joiner, name))
                assert list(got.parameters) == list(inspect.signature(want).parameters), name
                assert got.return_annotation == inspect.signature(want).return_annotation, name
        assert joiner.position == 0 and joiner.error is None and joiner.running
        clip.joiner = joiner
    finally:
        clip.stop_joiner()  # through the protocol: cancel, then wait
    assert not joiner.running and not joiner.ok and not clip.path.exists()
    clip.remove_temp()


def test_a_clip_holds_the_types_it_names(tmp_path):
    clip = _clip(tmp_path)
    (chunk,) = clip.chunks(3)
    assert isinstance(chunk.part, TimelinePart) and len(chunk.part) == clip.total == 3
    assert isinstance(clip.timeline, Timeline) and isinstance(clip.encoding, Encoding)
    clip.remove_temp()
