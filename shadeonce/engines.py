"""Engine conventions: how each engine's built-ins map onto an effect's interface, as data.

An effect names its interface in its own words (DESIGN.md's table: `model`, `view_proj`, a
world-space `normal_matrix`, `eye_pos`, ...). No engine has exactly those built-ins, so each row
of MAPPINGS says, for one engine, what fills one name of the interface: the engine's own built-in
when there is one, else how the host computes it. The engine packages (`emit --package`) and
docs/engines.md (written from this table by `engines_markdown`; a test keeps them equal) read it.

Names the interface has that no row lists are the effect's own uniforms (`ambient`, `strength`),
which a host sets by the reflection's names; and every name of the reflection is the user's, never
a `so_` name, except varyings, which no engine binds.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Mapping:
    """One interface name and what fills it in one engine."""

    name: str  # the effect's name (DESIGN.md)
    kind: str  # attribute, uniform, texture, output
    engine: str  # the engine's built-in, or how the host computes the value
    note: str = ""


ENGINE_NAMES = {"three": "three.js (RawShaderMaterial, glslVersion THREE.GLSL3; target glsl_es)",
                "webgpu": "raw WebGPU (target wgsl)",
                "vulkan": "Vulkan (target glsl_vk, or glsl_vk_separate)",
                "d3d": "Direct3D 11/12 (target hlsl)"}

# an engine without built-ins for them: the application fills these from its camera and light
_CAMERA_AND_LIGHT = (
    Mapping("eye_pos", "uniform", "the camera's world position"),
    Mapping("light_pos", "uniform", "world position with w = 1 (point) or direction with w = 0"),
)

MAPPINGS: dict[str, tuple[Mapping, ...]] = {
    "three": (
        Mapping("position", "attribute", "position", "BufferGeometry attribute"),
        Mapping("normal", "attribute", "normal", "BufferGeometry attribute"),
        Mapping("uv", "attribute", "uv", "BufferGeometry attribute"),
        Mapping("tangent", "attribute", "tangent", "after geometry.computeTangents() (vec4, w = handedness)"),
        Mapping("model", "uniform", "modelMatrix", "object.matrixWorld"),
        Mapping("view_proj", "uniform", "projectionMatrix * viewMatrix",
                "camera.projectionMatrix times camera.matrixWorldInverse, computed per draw"),
        Mapping("normal_matrix", "uniform", "new Matrix3().getNormalMatrix(object.matrixWorld)",
                "world space; three's own normalMatrix is in view space and does not fit"),
        Mapping("eye_pos", "uniform", "cameraPosition", "the camera's world position"),
        Mapping("light_pos", "uniform", "light.getWorldPosition() with w = 1 (point) or the direction with w = 0",
                "set by the application from its light"),
        Mapping("color", "output", "the canvas colour attachment", "out vec4 at location 0"),
    ),
    "webgpu": (
        Mapping("position", "attribute", "@location(i) from the reflection", "vertex buffer layout per attribute"),
        Mapping("normal", "attribute", "@location(i) from the reflection"),
        Mapping("uv", "attribute", "@location(i) from the reflection"),
        Mapping("tangent", "attribute", "@location(i) from the reflection", "vec4, w = handedness"),
        Mapping("model", "uniform", "the object's world matrix, column-major at the reflection's offset"),
        Mapping("view_proj", "uniform", "projection * view with WebGPU's clip depth 0..1",
                "e.g. a perspectiveZO projection; y up as in GL"),
        Mapping("normal_matrix", "uniform", "inverse transpose of model's 3x3", "three columns of 16 bytes each"),
        *_CAMERA_AND_LIGHT,
        Mapping("color", "output", "colour target 0"),
    ),
    "vulkan": (
        Mapping("position", "attribute", "VkVertexInputAttributeDescription.location from the reflection"),
        Mapping("normal", "attribute", "location from the reflection"),
        Mapping("uv", "attribute", "location from the reflection"),
        Mapping("tangent", "attribute", "location from the reflection", "vec4, w = handedness"),
        Mapping("model", "uniform", "set 0 binding 0 (vertex block), std140, column-major",
                "offsets and sizes from the reflection's uniform_buffers"),
        Mapping("view_proj", "uniform", "projection * view with Vulkan's clip space",
                "depth 0..1 and y down: flip y in the projection or use a negative viewport height"),
        Mapping("normal_matrix", "uniform", "inverse transpose of model's 3x3", "std140: three columns of 16 bytes"),
        *_CAMERA_AND_LIGHT,
        Mapping("color", "output", "colour attachment 0 (location 0)"),
    ),
    "d3d": (
        Mapping("position", "attribute", "semantic POSITION", "D3D11_INPUT_ELEMENT_DESC SemanticName"),
        Mapping("normal", "attribute", "semantic NORMAL"),
        Mapping("uv", "attribute", "semantic TEXCOORD0", "attributes without a semantic of their own get TEXCOORDn"),
        Mapping("tangent", "attribute", "semantic TANGENT", "float4, w = handedness"),
        Mapping("model", "uniform", "cbuffer b0 (vertex), column_major",
                "a DirectXMath XMMATRIX (row vectors) is uploaded as it is, without XMMatrixTranspose"),
        Mapping("view_proj", "uniform", "view * projection in DirectXMath's order, uploaded as it is",
                "D3D's clip depth is 0..1, y up"),
        Mapping("normal_matrix", "uniform", "inverse transpose of model's 3x3, stored as model is",
                "the first three rows of an XMMATRIX, 16 bytes each (not a packed XMFLOAT3X3)"),
        *_CAMERA_AND_LIGHT,
        Mapping("color", "output", "SV_Target0"),
    ),
}

# what every engine must set on each texture's sampler to match the interpreter (the reflection's
# sampler_state), in each engine's words: for a texture that declares no state; one that does
# (docs/textures.md) gets its filter, wrap, border colour and comparison from its sampler_state
SAMPLERS = {
    "three": "wrapS = wrapT = THREE.RepeatWrapping; magFilter = THREE.LinearFilter; minFilter = "
             "THREE.LinearMipmapLinearFilter where the reflection says mipmaps, else THREE.LinearFilter",
    "webgpu": "addressModeU/V 'repeat'; magFilter, minFilter 'linear'; mipmapFilter 'linear' where mipmaps",
    "vulkan": "VK_FILTER_LINEAR, VK_SAMPLER_ADDRESS_MODE_REPEAT, VK_SAMPLER_MIPMAP_MODE_LINEAR where mipmaps "
              "(else one mip level); combined image sampler at set 0 binding 2 + k",
    "d3d": "D3D11_FILTER_MIN_MAG_MIP_LINEAR, D3D11_TEXTURE_ADDRESS_WRAP; texture t<k>, sampler s<k>",
}


def mapping(engine: str) -> tuple[Mapping, ...]:
    if engine not in MAPPINGS:
        raise KeyError(f"unknown engine {engine!r}; accepted: {', '.join(MAPPINGS)}")
    return MAPPINGS[engine]


def engines_markdown() -> str:
    """The tables of docs/engines.md, one per engine."""
    parts = []
    for engine, rows in MAPPINGS.items():
        parts.append(f"### {ENGINE_NAMES[engine]}\n")
        parts.append("| effect name | kind | filled by | note |")
        parts.append("| --- | --- | --- | --- |")
        for row in rows:
            parts.append(f"| `{row.name}` | {row.kind} | {row.engine} | {row.note} |")
        parts.append(f"\nTextures: {SAMPLERS[engine]}; a texture that declares its sampler state takes it "
                     f"from the reflection's sampler_state (docs/textures.md).\n")
    return "\n".join(parts)
