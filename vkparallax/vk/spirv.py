"""Finding the shipped SPIR-V, and a small reflector: descriptor bindings and uniform-block
member offsets read from the module itself, so layouts are derived from the shader."""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from ..errors import InputError

_OP_NAME, _OP_MEMBER_NAME = 5, 6
_OP_TYPE_IMAGE, _OP_TYPE_SAMPLER, _OP_TYPE_SAMPLED_IMAGE = 25, 26, 27
_OP_TYPE_STRUCT, _OP_TYPE_POINTER, _OP_VARIABLE = 30, 32, 59
_OP_DECORATE, _OP_MEMBER_DECORATE = 71, 72
_OP_FUNCTION = 54
_DEC_BLOCK, _DEC_BUFFER_BLOCK, _DEC_BINDING, _DEC_SET, _DEC_OFFSET = 2, 3, 33, 34, 35
_SC_UNIFORM_CONSTANT, _SC_UNIFORM, _SC_STORAGE_BUFFER = 0, 2, 12


def load_spirv(name: str) -> bytes:
    """Bytes of spirv/<name>.spv as shipped in the package (vkparallax.spirv), or from the
    folder in VKPARALLAX_SPIRV_DIR (shader development, tools/checks/mutants.py)."""
    override = os.environ.get("VKPARALLAX_SPIRV_DIR")
    if override:
        try:
            return (Path(override) / f"{name}.spv").read_bytes()
        except OSError as e:
            raise InputError(f"VKPARALLAX_SPIRV_DIR: cannot read {name}.spv: {e}") from None
    try:
        return resources.files("vkparallax.spirv").joinpath(f"{name}.spv").read_bytes()
    except (FileNotFoundError, ModuleNotFoundError):
        pass
    src = Path(__file__).resolve().parents[2] / "spirv" / f"{name}.spv"  # running from source
    try:
        return src.read_bytes()
    except OSError:
        raise InputError(
            f"shader {name}.spv is missing from the installation: run `make "
            "shaders` in the source tree or reinstall vkparallax"
        ) from None


@dataclass(frozen=True)
class Binding:
    set: int
    binding: int
    kind: str  # uniform_buffer | storage_buffer | combined_image_sampler | storage_image | ...
    name: str  # a block's type name (Params, Tiles), an image's or sampler's variable name


@dataclass(frozen=True)
class Reflection:
    bindings: list[Binding]
    blocks: dict[str, list[tuple[str, int]]]  # block type name -> [(member, offset)]


def reflect(code: bytes) -> Reflection:
    """Descriptor bindings and block member offsets of a SPIR-V module."""
    words = struct.unpack(f"<{len(code) // 4}I", code)
    if words[0] != 0x07230203:
        raise InputError("not a SPIR-V module (bad magic number)")
    names: dict[int, str] = {}
    member_names: dict[tuple[int, int], str] = {}
    decos: dict[int, dict[int, int]] = {}
    offsets: dict[int, dict[int, int]] = {}
    types: dict[int, tuple] = {}
    variables: list[tuple[int, int, int]] = []  # (result id, pointer type, storage class)
    i = 5
    while i < len(words):
        count, op = words[i] >> 16, words[i] & 0xFFFF
        if op == _OP_FUNCTION:  # names, decorations, types and globals all come before
            break  # the first function (SPIR-V's logical layout): the rest is code
        ops = words[i + 1 : i + count]
        if op == _OP_NAME:
            names[ops[0]] = _string(ops[1:])
        elif op == _OP_MEMBER_NAME:
            member_names[(ops[0], ops[1])] = _string(ops[2:])
        elif op == _OP_DECORATE:
            decos.setdefault(ops[0], {})[ops[1]] = ops[2] if len(ops) > 2 else 1
        elif op == _OP_MEMBER_DECORATE and ops[2] == _DEC_OFFSET:
            offsets.setdefault(ops[0], {})[ops[1]] = ops[3]
        elif op in (_OP_TYPE_IMAGE, _OP_TYPE_SAMPLER, _OP_TYPE_SAMPLED_IMAGE, _OP_TYPE_STRUCT):
            types[ops[0]] = (op, *ops[1:])
        elif op == _OP_TYPE_POINTER:
            types[ops[0]] = (op, ops[1], ops[2])
        elif op == _OP_VARIABLE:
            variables.append((ops[1], ops[0], ops[2]))
        i += count
    bindings = []
    for var, ptr, sc in variables:
        d = decos.get(var, {})
        if _DEC_BINDING not in d:
            continue
        pointee = types[ptr][2]
        t = types[pointee]
        if t[0] == _OP_TYPE_SAMPLED_IMAGE:
            kind = "combined_image_sampler"
        elif t[0] == _OP_TYPE_SAMPLER:
            kind = "sampler"
        elif t[0] == _OP_TYPE_IMAGE:
            kind = "storage_image" if t[6] == 2 else "sampled_image"
        elif sc == _SC_STORAGE_BUFFER or _DEC_BUFFER_BLOCK in decos.get(pointee, {}):
            kind = "storage_buffer"
        else:
            kind = "uniform_buffer"
        # Blocks are named by their type (`buffer Tiles { ... }`, instance often anonymous),
        # images and samplers by their variable.
        block = kind in ("uniform_buffer", "storage_buffer")
        name = (names.get(pointee) if block else None) or names.get(var, "")
        bindings.append(Binding(d.get(_DEC_SET, 0), d[_DEC_BINDING], kind, name))
    blocks = {}
    for tid, offs in offsets.items():
        blocks[names.get(tid, str(tid))] = [
            (member_names.get((tid, m), str(m)), o) for m, o in sorted(offs.items())
        ]
    return Reflection(sorted(bindings, key=lambda b: (b.set, b.binding)), blocks)


def _string(ws: tuple[int, ...]) -> str:
    raw = struct.pack(f"<{len(ws)}I", *ws)
    return raw.split(b"\0", 1)[0].decode()
