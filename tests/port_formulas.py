"""The five LearnOpenGL ports' originals in NumPy, and how the port tests run a port.

Each formula is written from the original GLSL (LearnOpenGL's lessons), not from the port: the
same sums, loops and rules, vectorized or per sample. tests/test_ports.py holds the ports'
interpreter to them; tests/test_ports_render.py holds every target's output on the real drivers
to them. A formula takes the user's inputs of one stage by name ({input name: value}: per-sample
values (n, k), uniforms in their type's shape, textures (H, W, 4)) and returns what the original
computes: the fragment colour (n, 4), or {output name: (n, k)} for a vertex stage.
"""
from __future__ import annotations

import runpy
from pathlib import Path

import numpy as np

from dsl.domain import declared_in, random_inputs
from dsl.interp import evaluate
from dsl.passes import optimize
from dsl.scene import scene_from_dict

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
PORTS = ("pbr", "parallax_occlusion", "shadow_mapping", "skinning", "tonemap")
N = 512
TOLERANCE = 1e-5


def port(name: str):
    return runpy.run_path(str(EXAMPLES / f"{name}.py"))["effect"]


def program_of(name: str, form: str, settings: dict | None = None):
    effect = port(name)
    scene = effect.default_scene if settings is None else \
        scene_from_dict({"name": "test", "settings": settings}, f"<test scene {settings}>")
    program = effect.trace(scene)
    return program if form == "traced" else optimize(program, check=True, preshade=False)


def inputs_of(program, stage: str, seed: int, n: int = N) -> dict:
    """In-domain random inputs of one stage, as `check` draws them (the port's declarations)."""
    rng = np.random.default_rng(seed)
    with declared_in(program.domains):
        return random_inputs(getattr(program, stage).inputs, n, rng)


def run(program, stage: str, inputs: dict) -> dict:
    names = {node.attr[1] for node in getattr(program, stage).inputs}
    return evaluate(getattr(program, stage), {k: v for k, v in inputs.items() if k in names}, "fp64")


def close(got, want, where=None):
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    if where is not None:
        got, want = got[where], want[where]
    np.testing.assert_allclose(got, want, rtol=TOLERANCE, atol=TOLERANCE)


# ----- the originals' mathematics in NumPy -------------------------------------------------------

def normalize(x):
    return x / np.linalg.norm(x, axis=-1, keepdims=True)


def dot(a, b):
    return np.sum(a * b, axis=-1)


def transform(m, x, w):
    """(m * vec4(x, w)) for each sample: m is a 4x4 row-major NumPy matrix as GLSL writes it."""
    return np.c_[x, np.full(len(x), w)] @ m.T


def sample(texels, uv, filter="linear", wrap="repeat", border=(0.0, 0.0, 0.0, 0.0)):
    """GL's texture() on level 0: row i, column j is the texel centred at ((j + .5) / W, (i + .5) / H)."""
    h, w, _ = texels.shape

    def fetch(i, j):
        if wrap == "repeat":
            return texels[np.mod(i, h), np.mod(j, w)]
        outside = (i < 0) | (i >= h) | (j < 0) | (j >= w)
        inside = texels[np.clip(i, 0, h - 1), np.clip(j, 0, w - 1)]
        return np.where(outside[:, None], np.asarray(border, dtype=np.float64), inside)

    x, y = uv[:, 0] * w, uv[:, 1] * h
    if filter == "nearest":
        return fetch(np.floor(y).astype(np.int64), np.floor(x).astype(np.int64))
    x, y = x - 0.5, y - 0.5
    j0, i0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
    fx, fy = (x - j0)[:, None], (y - i0)[:, None]
    top = fetch(i0, j0) * (1 - fx) + fetch(i0, j0 + 1) * fx
    bottom = fetch(i0 + 1, j0) * (1 - fx) + fetch(i0 + 1, j0 + 1) * fx
    return top * (1 - fy) + bottom * fy


def mix(a, b, t):
    return a * (1 - t) + b * t



# ----- pbr: src/6.pbr/1.1.lighting/1.1.pbr.vs and .fs ----------------------------------------------

def pbr_fragment(i):
    n = normalize(i["Normal"])
    v = normalize(i["camPos"] - i["WorldPos"])
    albedo, metallic, roughness = i["albedo"], float(i["metallic"]), float(i["roughness"])
    f0 = mix(np.full(3, 0.04), albedo, metallic)
    lo = np.zeros_like(n)
    for position, colour in zip(i["lightPositions"], i["lightColors"]):
        l = normalize(position - i["WorldPos"])
        h = normalize(v + l)
        distance = np.linalg.norm(position - i["WorldPos"], axis=1)
        radiance = colour * (1 / distance ** 2)[:, None]
        a2 = roughness ** 4
        d = a2 / (np.pi * (np.maximum(dot(n, h), 0) ** 2 * (a2 - 1) + 1) ** 2)
        k = (roughness + 1) ** 2 / 8
        n_dot_v, n_dot_l = np.maximum(dot(n, v), 0), np.maximum(dot(n, l), 0)
        g = n_dot_v / (n_dot_v * (1 - k) + k) * n_dot_l / (n_dot_l * (1 - k) + k)
        cos_theta = np.clip(dot(h, v), 0, 1)
        fresnel = f0 + (1 - f0) * np.clip(1 - cos_theta, 0, 1)[:, None] ** 5
        specular = (d * g)[:, None] * fresnel / (4 * n_dot_v * n_dot_l + 0.0001)[:, None]
        k_d = (1 - fresnel) * (1 - metallic)
        lo += (k_d * albedo / np.pi + specular) * radiance * n_dot_l[:, None]
    colour = 0.03 * albedo * float(i["ao"]) + lo
    colour = colour / (colour + 1)
    return np.c_[colour ** (1 / 2.2), np.ones(len(n))]


def pbr_vertex(i):
    world = transform(i["model"], i["aPos"], 1.0)
    return {"position": (i["projection"] @ i["view"] @ world.T).T, "WorldPos": world[:, :3],
            "Normal": i["aNormal"] @ i["model"][:3, :3].T, "TexCoords": i["aTexCoords"]}


# ----- parallax occlusion: src/5.advanced_lighting/5.3.parallax_occlusion_mapping/ ---------------

def parallax_fragment(i):
    n = len(i["TexCoords"])
    view_dir = normalize(i["TangentViewPos"] - i["TangentFragPos"])
    depth_map, scale = i["depthMap"], float(i["heightScale"])

    def depth_at(uv):
        return sample(depth_map, uv[None, :])[0, 0]

    final = np.empty((n, 2))
    for s in range(n):  # the ray march per pixel, as the original's while loop
        num_layers = mix(32.0, 8.0, abs(view_dir[s, 2]))
        layer_depth = 1.0 / num_layers
        delta = view_dir[s, :2] / view_dir[s, 2] * scale / num_layers
        layer, coords = 0.0, i["TexCoords"][s].copy()
        depth = depth_at(coords)
        while layer < depth:
            coords = coords - delta
            depth = depth_at(coords)
            layer += layer_depth
        previous = coords + delta
        after = depth - layer
        before = depth_at(previous) - layer + layer_depth
        weight = after / (after - before)
        final[s] = previous * weight + coords * (1 - weight)
    discard = (final[:, 0] > 1) | (final[:, 1] > 1) | (final[:, 0] < 0) | (final[:, 1] < 0)
    normal = normalize(sample(i["normalMap"], final)[:, :3] * 2 - 1)
    colour = sample(i["diffuseMap"], final)[:, :3]
    light_dir = normalize(i["TangentLightPos"] - i["TangentFragPos"])
    diffuse = np.maximum(dot(light_dir, normal), 0)[:, None] * colour
    halfway = normalize(light_dir + view_dir)
    specular = 0.2 * np.maximum(dot(normal, halfway), 0)[:, None] ** 32
    return np.c_[0.1 * colour + diffuse + specular, np.ones(n)], discard


def tbn_rows(i):
    m3 = i["model"][:3, :3]
    return [normalize(i[k] @ m3.T) for k in ("aTangent", "aBitangent", "aNormal")]


def parallax_vertex(i):
    world = transform(i["model"], i["aPos"], 1.0)
    t, b, nrm = tbn_rows(i)

    def tangent_space(x):
        return np.stack([dot(t, x), dot(b, x), dot(nrm, x)], axis=1)

    return {"position": (i["projection"] @ i["view"] @ world.T).T, "FragPos": world[:, :3],
            "TexCoords": i["aTexCoords"], "TangentLightPos": tangent_space(i["lightPos"]),
            "TangentViewPos": tangent_space(i["viewPos"]), "TangentFragPos": tangent_space(world[:, :3])}


# ----- shadow mapping: src/5.advanced_lighting/3.1.3.shadow_mapping/ ------------------------------

# the lesson's shadow map: GL_NEAREST, GL_CLAMP_TO_BORDER with a white border
SHADOW_SAMPLER = dict(filter="nearest", wrap="border", border=(1.0, 1.0, 1.0, 1.0))


def shadow_fragment(i):
    n = len(i["FragPos"])
    normal = normalize(i["Normal"])
    light_dir = normalize(i["lightPos"] - i["FragPos"])
    light_space = i["FragPosLightSpace"]
    proj = light_space[:, :3] / light_space[:, 3:] * 0.5 + 0.5
    bias = np.maximum(0.05 * (1 - dot(normal, light_dir)), 0.005)
    texel = 1.0 / np.array(i["shadowMap"].shape[1::-1], dtype=np.float64)  # 1 / textureSize: (width, height)
    shadow = np.zeros(n)
    for x in (-1, 0, 1):
        for y in (-1, 0, 1):
            pcf_depth = sample(i["shadowMap"], proj[:, :2] + np.array([x, y]) * texel, **SHADOW_SAMPLER)[:, 0]
            shadow += np.where(proj[:, 2] - bias > pcf_depth, 1.0, 0.0)
    shadow = np.where(proj[:, 2] > 1.0, 0.0, shadow / 9)
    colour = sample(i["diffuseTexture"], i["TexCoords"])[:, :3]
    light_colour = 0.3
    view_dir = normalize(i["viewPos"] - i["FragPos"])
    diffuse = np.maximum(dot(light_dir, normal), 0)[:, None] * light_colour
    halfway = normalize(light_dir + view_dir)
    specular = np.maximum(dot(normal, halfway), 0)[:, None] ** 64 * light_colour
    lighting = (0.3 * colour + (1 - shadow)[:, None] * (diffuse + specular)) * colour
    return np.c_[lighting, np.ones(n)]


def shadow_vertex(i):
    world = transform(i["model"], i["aPos"], 1.0)
    normal_matrix = np.linalg.inv(i["model"][:3, :3]).T
    return {"position": (i["projection"] @ i["view"] @ world.T).T, "FragPos": world[:, :3],
            "Normal": i["aNormal"] @ normal_matrix.T, "TexCoords": i["aTexCoords"],
            "FragPosLightSpace": transform(i["lightSpaceMatrix"], world[:, :3], 1.0)}


# ----- skinning: src/8.guest/2020/skeletal_animation/anim_model.vs ----------------------------------

def skinning_vertex(i):
    bones = np.asarray(i["finalBonesMatrices"])
    n = len(i["pos"])
    position = np.empty((n, 4))
    normal = np.empty((n, 3))
    for s in range(n):  # the original's loop: -1 continues, an id past the bones breaks
        p, nrm = np.r_[i["pos"][s], 1.0], np.zeros(3)
        total = np.zeros(4)
        for slot in range(4):
            bone = int(i["boneIds"][s, slot])
            if bone == -1:
                continue
            if bone >= 100:
                total, nrm = p, i["norm"][s]
                break
            total = total + bones[bone] @ p * i["weights"][s, slot]
            nrm = nrm + bones[bone][:3, :3] @ i["norm"][s] * i["weights"][s, slot]
        position[s], normal[s] = total, nrm
    world = position @ i["model"].T
    return {"position": world @ (i["projection"] @ i["view"]).T, "TexCoords": i["tex"],
            "Normal": normal @ i["model"][:3, :3].T}


def skinning_fragment(i):
    albedo = sample(i["texture_diffuse1"], i["TexCoords"])
    lambert = np.maximum(dot(normalize(i["Normal"]), i["lightDir"]), 0)
    return np.c_[albedo[:, :3] * (0.2 + 0.8 * lambert)[:, None], albedo[:, 3]]


def skinning_ids(rng, n):
    """Bone ids in the port's declared domain with each rule well represented: unused slots
    (-1), ids past the 100 bones, and real bones."""
    kind = rng.choice(3, size=(n, 4), p=[0.2, 0.1, 0.7])
    return np.where(kind == 0, -1, np.where(kind == 1, rng.integers(100, 104, (n, 4)),
                                            rng.integers(0, 100, (n, 4)))).astype(np.int64)


# ----- tone map: src/5.advanced_lighting/6.hdr/6.hdr.fs, and Narkowicz's ACES fit ------------------

def tonemap_fragment(i, operator):
    hdr_colour = sample(i["hdrBuffer"], i["TexCoords"])[:, :3]
    exposure = float(i.get("exposure", 0.0))  # reinhard reads no exposure: it is no input there
    if operator == "exposure":
        mapped = 1 - np.exp(-hdr_colour * exposure)
    elif operator == "reinhard":
        mapped = hdr_colour / (hdr_colour + 1)
    else:
        x = hdr_colour * exposure
        mapped = np.clip(x * (2.51 * x + 0.03) / (x * (2.43 * x + 0.59) + 0.14), 0, 1)
    result = mapped if bool(i["hdr"]) else hdr_colour
    return np.c_[result ** (1 / 2.2), np.ones(len(result))]


def tonemap_vertex(i):
    """The port's own full-screen stage (the lesson draws a quad): positions and coordinates pass through."""
    return {"position": np.c_[i["aPos"], np.ones(len(i["aPos"]))], "TexCoords": i["aTexCoords"]}


# ----- inputs that exercise each rule ---------------------------------------------------------------

def shadow_inputs(inputs: dict, n: int) -> dict:
    """Light-space positions that land on the map, most of them in front of the far plane, and a
    map wider than high (textureSize is (width, height)): the declared domains alone put almost
    every sample off the map."""
    rng = np.random.default_rng(40)
    inputs = dict(inputs)
    inputs["FragPosLightSpace"] = np.c_[rng.uniform(-1.2, 1.2, (n, 2)), rng.uniform(-1.0, 1.1, n), np.ones(n)] \
        * rng.uniform(0.5, 4.0, (n, 1))
    inputs["shadowMap"] = rng.uniform(0.0, 1.0, (8, 16, 4))
    return inputs


def hdr_buffer(seed: int) -> np.ndarray:
    """An HDR buffer: texels past 1, which is what the tone map is for."""
    return np.random.default_rng(seed).uniform(0.0, 8.0, (8, 8, 4))
