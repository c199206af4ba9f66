"""Cook-Torrance with the GGX distribution, one light: the PBR shading of LearnOpenGL's spheres.

    D = a^2 / (pi * ((n.h)^2 (a^2 - 1) + 1)^2)        a = roughness^2 (GGX / Trowbridge-Reitz)
    G = G1(n.v) G1(n.l),  G1(x) = x / (x (1 - k) + k),  k = (roughness + 1)^2 / 8   (Schlick-GGX)
    F = F0 + (1 - F0) (1 - h.v)^5,  F0 = mix(0.04, albedo, metallic)                 (Schlick)
    colour = ambient * albedo + (kD * albedo / pi + D G F / (4 n.v n.l + 1e-4)) * light_color * n.l
    kD = (1 - F) (1 - metallic), then Reinhard tone mapping and gamma 2.2

At a smooth sphere's highlight D's denominator is tiny for a good reason: at roughness 0.05 and
n.h = 1 it is pi * a^4 = 1.2e-10, and D = 1 / (pi a^2) = 5e4. A guard that clamps such a
denominator to 6e-5 takes the highlight away; the guard pass's clamp at fp32's smallest normal
does not (tests/test_guards.py compares the spheres with a NumPy formula).
"""
import math

from dsl import Effect, dot, mat4, max_, mix, normalize, pow_, saturate, vec3, vec4


def vertex(v, scene):
    position = v.attribute("position", vec3)
    normal = v.attribute("normal", vec3)
    model = v.uniform("model", mat4)
    world = model * vec4(position, 1.0)
    v.position(v.uniform("view_proj", mat4) * world)
    v.out("normal_ws", (model * vec4(normal, 0.0)).xyz)
    v.out("view_ws", v.uniform("eye_pos", vec3) - world.xyz)
    v.out("light_ws", v.uniform("light_pos", vec4).xyz - world.xyz)


def distribution_ggx(n_dot_h, roughness):
    a = roughness * roughness
    a2 = a * a
    denom = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0
    return a2 / (math.pi * denom * denom)


def geometry_schlick_ggx(n_dot_x, roughness):
    k = (roughness + 1.0) * (roughness + 1.0) / 8.0
    return n_dot_x / (n_dot_x * (1.0 - k) + k)


def fragment(f, scene):
    n = normalize(f.varying("normal_ws", vec3))
    view = normalize(f.varying("view_ws", vec3))
    light = normalize(f.varying("light_ws", vec3))
    half = normalize(view + light)
    albedo = f.uniform("albedo", vec3)
    metallic = f.uniform("metallic", float)
    roughness = f.uniform("roughness", float)

    n_dot_v = max_(dot(n, view), 0.0)
    n_dot_l = max_(dot(n, light), 0.0)
    f0 = mix(vec3(0.04, 0.04, 0.04), albedo, metallic)
    fresnel = f0 + (1.0 - f0) * pow_(saturate(1.0 - max_(dot(half, view), 0.0)), 5.0)
    d = distribution_ggx(max_(dot(n, half), 0.0), roughness)
    g = geometry_schlick_ggx(n_dot_v, roughness) * geometry_schlick_ggx(n_dot_l, roughness)
    specular = fresnel * (d * g / (4.0 * n_dot_v * n_dot_l + 0.0001))
    diffuse = (1.0 - fresnel) * (1.0 - metallic) * albedo * (1.0 / math.pi)
    lit = f.uniform("ambient", vec3) * albedo + (diffuse + specular) * f.uniform("light_color", vec3) * n_dot_l
    mapped = lit / (lit + 1.0)
    f.out("color", vec4(pow_(mapped, vec3(1.0 / 2.2, 1.0 / 2.2, 1.0 / 2.2)), 1.0))


effect = Effect("ggx_spheres", vertex, fragment, doc=__doc__)
