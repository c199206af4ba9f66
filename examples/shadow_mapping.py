"""Shadow mapping with 3x3 percentage-closer filtering: a port of LearnOpenGL's lesson
(src/5.advanced_lighting/3.1.3.shadow_mapping/3.1.3.shadow_mapping.vs and .fs).

The fragment projects itself into the light's clip space, compares its depth (less a bias that
grows with the slope to the light) with the shadow map at the 3x3 texels around it, and lights
the unshadowed fraction with Blinn-Phong; beyond the light's far plane nothing is shadowed. The
shadow map is sampled nearest and clamped to a white border (depth 1: nothing outside the map
casts a shadow), as the lesson sets it up. The interface is the original's: attributes aPos,
aNormal, aTexCoords; uniforms projection, view, model, lightSpaceMatrix, lightPos, viewPos;
textures diffuseTexture, shadowMap; output FragColor. The interface block VS_OUT becomes its
members as varyings (FragPos, Normal, TexCoords, FragPosLightSpace), which a host never binds.
"""
from dsl import (Effect, dot, fori_loop, function, inverse, mat3, mat4, max_, normalize, pow_, select, texture,
                 texture_size, to_float, transpose, vec2, vec3, vec4)


def vertex(v, scene):
    a_pos = v.attribute("aPos", vec3, kind="position")
    a_normal = v.attribute("aNormal", vec3, kind="unit")
    a_tex_coords = v.attribute("aTexCoords", vec2, kind="texcoord")
    projection = v.uniform("projection", mat4, kind="invertible")
    view = v.uniform("view", mat4, kind="transform")
    model = v.uniform("model", mat4, kind="transform")
    light_space_matrix = v.uniform("lightSpaceMatrix", mat4, kind="invertible")

    frag_pos = (model * vec4(a_pos, 1.0)).xyz
    v.out("FragPos", frag_pos)
    v.out("Normal", transpose(inverse(mat3(model))) * a_normal)
    v.out("TexCoords", a_tex_coords)
    v.out("FragPosLightSpace", light_space_matrix * vec4(frag_pos, 1.0))
    v.position(projection * view * model * vec4(a_pos, 1.0))


def fragment(f, scene):
    frag_pos = f.varying("FragPos", vec3, kind="position")
    normal_in = f.varying("Normal", vec3, kind="direction")
    tex_coords = f.varying("TexCoords", vec2, kind="texcoord")
    frag_pos_light_space = f.varying("FragPosLightSpace", vec4, kind="position")
    light_pos = f.uniform("lightPos", vec3, kind="position")
    view_pos = f.uniform("viewPos", vec3, kind="position")
    # as the lesson sets it up: nearest texels, and depth 1 (nothing in front) outside the map
    shadow_map = f.texture("shadowMap", filter="nearest", wrap="border", border=(1.0, 1.0, 1.0, 1.0))

    @function(name="ShadowCalculation")
    def shadow_calculation(fragPosLightSpace, normal, lightDir):
        # the original reads fs_in.Normal and fs_in.FragPos; a function is given what it reads
        proj_coords = fragPosLightSpace.xyz / fragPosLightSpace.w * 0.5 + 0.5
        current_depth = proj_coords.z
        bias = max_(0.05 * (1.0 - dot(normal, lightDir)), 0.005)
        texel_size = 1.0 / to_float(texture_size(shadow_map, 0))

        def row(x, shadow):
            def texel(y, shadow):
                offset = vec2(to_float(x), to_float(y)) * texel_size
                pcf_depth = texture(shadow_map, proj_coords.xy + offset).r
                return shadow + select(current_depth - bias > pcf_depth, 1.0, 0.0)
            return fori_loop(-1, 2, texel, shadow)

        shadow = fori_loop(-1, 2, row, 0.0) / 9.0
        return select(proj_coords.z > 1.0, 0.0, shadow)  # beyond the light's far plane: lit

    color = texture(f.texture("diffuseTexture"), tex_coords).rgb
    normal = normalize(normal_in)
    light_color = vec3(0.3)
    ambient = 0.3 * color
    light_dir = normalize(light_pos - frag_pos)
    diffuse = max_(dot(light_dir, normal), 0.0) * light_color
    view_dir = normalize(view_pos - frag_pos)
    halfway_dir = normalize(light_dir + view_dir)
    specular = pow_(max_(dot(normal, halfway_dir), 0.0), 64.0) * light_color
    shadow = shadow_calculation(frag_pos_light_space, normal, light_dir)
    lighting = (ambient + (1.0 - shadow) * (diffuse + specular)) * color
    f.out("FragColor", vec4(lighting, 1.0))


effect = Effect("shadow_mapping", vertex, fragment, doc=__doc__)
