"""Parallax occlusion mapping: a port of LearnOpenGL's lesson
(src/5.advanced_lighting/5.3.parallax_occlusion_mapping/5.3.parallax_mapping.vs and .fs).

The fragment marches the view ray down through layers of the depth map until it passes below
the surface (an early-exit loop: each pixel stops where it hits), interpolates between the last
two layers, and discards what falls off the texture. Between 8 and 32 layers, more at grazing
views. The interface is the original's: attributes aPos, aNormal, aTexCoords, aTangent,
aBitangent; uniforms projection, view, model, lightPos, viewPos, heightScale; textures
diffuseMap, normalMap, depthMap; output FragColor. The original's interface block VS_OUT becomes
its members as varyings (FragPos, TexCoords, TangentLightPos, TangentViewPos, TangentFragPos),
which a host never binds. The original's reflectDir is never used, and is left out.
"""
from dsl import (Effect, abs_, dot, function, mat3, mat4, max_, mix, normalize, pow_, texture, transpose, vec2, vec3,
                 vec4, while_loop)

MIN_LAYERS = 8.0
MAX_LAYERS = 32.0


def vertex(v, scene):
    a_pos = v.attribute("aPos", vec3, kind="position")
    a_normal = v.attribute("aNormal", vec3, kind="unit")
    a_tex_coords = v.attribute("aTexCoords", vec2, kind="texcoord")
    a_tangent = v.attribute("aTangent", vec3, kind="unit")
    a_bitangent = v.attribute("aBitangent", vec3, kind="unit")
    projection = v.uniform("projection", mat4, kind="invertible")
    view = v.uniform("view", mat4, kind="transform")
    model = v.uniform("model", mat4, kind="transform")
    light_pos = v.uniform("lightPos", vec3, kind="position")
    view_pos = v.uniform("viewPos", vec3, kind="position")

    frag_pos = (model * vec4(a_pos, 1.0)).xyz
    T = normalize(mat3(model) * a_tangent)
    B = normalize(mat3(model) * a_bitangent)
    N = normalize(mat3(model) * a_normal)
    TBN = transpose(mat3(T, B, N))  # world to tangent space

    v.out("FragPos", frag_pos)
    v.out("TexCoords", a_tex_coords)
    v.out("TangentLightPos", TBN * light_pos)
    v.out("TangentViewPos", TBN * view_pos)
    v.out("TangentFragPos", TBN * frag_pos)
    v.position(projection * view * model * vec4(a_pos, 1.0))


def fragment(f, scene):
    tex_coords_in = f.varying("TexCoords", vec2, kind="texcoord")
    light_in = f.varying("TangentLightPos", vec3, kind="position")
    view_in = f.varying("TangentViewPos", vec3, kind="position")
    frag_in = f.varying("TangentFragPos", vec3, kind="position")
    height_scale = f.uniform("heightScale", float, range=(0.0, 1.0), typical=(0.0, 0.2))

    depth_map = f.texture("depthMap")

    @function(name="ParallaxMapping")
    def parallax_mapping(texCoords, viewDir):
        num_layers = mix(MAX_LAYERS, MIN_LAYERS, abs_(dot(vec3(0.0, 0.0, 1.0), viewDir)))
        layer_depth = 1.0 / num_layers
        delta_tex_coords = viewDir.xy / viewDir.z * height_scale / num_layers

        def above_surface(layer, coords, depth):
            return layer < depth

        def next_layer(layer, coords, depth):
            shifted = coords - delta_tex_coords
            return layer + layer_depth, shifted, texture(depth_map, shifted).r

        layer, coords, depth = while_loop(above_surface, next_layer,
                                          (0.0, texCoords, texture(depth_map, texCoords).r))
        previous = coords + delta_tex_coords
        after_depth = depth - layer
        before_depth = texture(depth_map, previous).r - layer + layer_depth
        weight = after_depth / (after_depth - before_depth)
        return previous * weight + coords * (1.0 - weight)

    view_dir = normalize(view_in - frag_in)
    tex_coords = parallax_mapping(tex_coords_in, view_dir)
    f.discard((tex_coords.x > 1.0) | (tex_coords.y > 1.0) | (tex_coords.x < 0.0) | (tex_coords.y < 0.0))

    normal = normalize(texture(f.texture("normalMap"), tex_coords).rgb * 2.0 - 1.0)
    color = texture(f.texture("diffuseMap"), tex_coords).rgb
    ambient = 0.1 * color
    light_dir = normalize(light_in - frag_in)
    diffuse = max_(dot(light_dir, normal), 0.0) * color
    halfway_dir = normalize(light_dir + view_dir)
    specular = vec3(0.2) * pow_(max_(dot(normal, halfway_dir), 0.0), 32.0)
    f.out("FragColor", vec4(ambient + diffuse + specular, 1.0))


effect = Effect("parallax_occlusion", vertex, fragment, doc=__doc__)
