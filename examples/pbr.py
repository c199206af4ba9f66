"""Cook-Torrance lighting from four point lights: a port of LearnOpenGL's PBR lesson
(src/6.pbr/1.1.lighting/1.1.pbr.vs and 1.1.pbr.fs).

The interface is the original's, so a host that drove it drives the port unchanged: attributes
aPos, aTexCoords, aNormal; uniforms projection, view, model, albedo, metallic, roughness, ao,
camPos and the arrays lightPositions[4] and lightColors[4]; the output FragColor. The per-light
sum is a counted loop and the BRDF's terms are functions, as in the original:

    D = a^2 / (pi ((n.h)^2 (a^2 - 1) + 1)^2),  a = roughness^2             (Trowbridge-Reitz GGX)
    G = G1(n.v) G1(n.l),  G1(x) = x / (x (1 - k) + k),  k = (roughness + 1)^2 / 8    (Schlick-GGX)
    F = F0 + (1 - F0) (1 - h.v)^5,  F0 = mix(0.04, albedo, metallic)                 (Schlick)
    Lo += (kD albedo / pi + D G F / (4 n.v n.l + 1e-4)) * colour / distance^2 * n.l,
    kD = (1 - F)(1 - metallic); then ambient 0.03 albedo ao, Reinhard and gamma 2.2.
"""
import math

from dsl import (Effect, array, clamp, dot, fori_loop, function, length, mat3, mat4, max_, mix, normalize, pow_, vec2,
                 vec3, vec4)

LIGHTS = 4


def vertex(v, scene):
    a_pos = v.attribute("aPos", vec3, kind="position")
    a_tex_coords = v.attribute("aTexCoords", vec2, kind="texcoord")
    a_normal = v.attribute("aNormal", vec3, kind="unit")
    projection = v.uniform("projection", mat4, kind="invertible")
    view = v.uniform("view", mat4, kind="transform")
    model = v.uniform("model", mat4, kind="transform")

    world_pos = (model * vec4(a_pos, 1.0)).xyz
    v.out("TexCoords", a_tex_coords)
    v.out("WorldPos", world_pos)
    v.out("Normal", mat3(model) * a_normal)
    v.position(projection * view * vec4(world_pos, 1.0))


@function(name="DistributionGGX")
def distribution_ggx(N, H, roughness):
    a = roughness * roughness
    a2 = a * a
    n_dot_h = max_(dot(N, H), 0.0)
    denom = n_dot_h * n_dot_h * (a2 - 1.0) + 1.0
    return a2 / (math.pi * denom * denom)


@function(name="GeometrySchlickGGX")
def geometry_schlick_ggx(NdotV, roughness):
    r = roughness + 1.0
    k = r * r / 8.0
    return NdotV / (NdotV * (1.0 - k) + k)


@function(name="GeometrySmith")
def geometry_smith(N, V, L, roughness):
    return geometry_schlick_ggx(max_(dot(N, L), 0.0), roughness) * geometry_schlick_ggx(max_(dot(N, V), 0.0),
                                                                                           roughness)


@function(name="fresnelSchlick")
def fresnel_schlick(cosTheta, F0):
    return F0 + (1.0 - F0) * pow_(clamp(1.0 - cosTheta, 0.0, 1.0), 5.0)


def fragment(f, scene):
    world_pos = f.varying("WorldPos", vec3, kind="position")
    normal = f.varying("Normal", vec3, kind="direction")
    albedo = f.uniform("albedo", vec3, kind="colour")
    metallic = f.uniform("metallic", float, range=(0.0, 1.0))
    roughness = f.uniform("roughness", float, range=(0.0, 1.0))
    ao = f.uniform("ao", float, range=(0.0, 1.0))
    light_positions = f.uniform("lightPositions", array(vec3, LIGHTS), kind="position")
    light_colors = f.uniform("lightColors", array(vec3, LIGHTS), range=(0.0, 1000.0), typical=(0.0, 300.0))
    cam_pos = f.uniform("camPos", vec3, kind="position")

    N = normalize(normal)
    V = normalize(cam_pos - world_pos)
    F0 = mix(vec3(0.04), albedo, metallic)

    def light(i, Lo):
        to_light = light_positions[i] - world_pos
        L = normalize(to_light)
        H = normalize(V + L)
        distance = length(to_light)
        radiance = light_colors[i] * (1.0 / (distance * distance))
        NDF = distribution_ggx(N, H, roughness)
        G = geometry_smith(N, V, L, roughness)
        F = fresnel_schlick(clamp(dot(H, V), 0.0, 1.0), F0)
        n_dot_l = max_(dot(N, L), 0.0)
        specular = NDF * G * F / (4.0 * max_(dot(N, V), 0.0) * n_dot_l + 0.0001)
        kD = (vec3(1.0) - F) * (1.0 - metallic)
        return Lo + (kD * albedo / math.pi + specular) * radiance * n_dot_l

    Lo = fori_loop(0, LIGHTS, light, vec3(0.0))
    color = vec3(0.03) * albedo * ao + Lo
    color = color / (color + vec3(1.0))  # Reinhard
    color = pow_(color, vec3(1.0 / 2.2))
    f.out("FragColor", vec4(color, 1.0))


effect = Effect("pbr", vertex, fragment, doc=__doc__)
