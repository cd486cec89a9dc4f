#!/usr/bin/env python3
"""Converts one of secondlight's glTF scenes to a Mitsuba 3 scene (XML + PLY).

The conversion follows the conventions of DESIGN.md ("Conventions"), which
independent reference renders rely on:

- meshes: every triangle primitive of the default scene's node tree, written
  as one binary PLY in world space (positions and the vertex normals, which
  are our shading normals; a node with a negative determinant flips the
  winding, as glTF says);
- materials: mapped to our BSDFs by the rule of `sl-scene`'s glTF importer
  (`bsdf_kind` in crates/sl-scene/src/gltf_import/materials.rs), for the
  kinds Mitsuba renders exactly (`material_kind`): metallic 0 and roughness
  1 -> Lambertian; metallic 1 and roughness² < 1e-3 -> perfect mirror of
  the base colour; a white metal (metallic 1, base colour 1) -> GGX
  `roughconductor` with Fresnel 1; transmission 1 with a volume -> smooth
  `dielectric`, or GGX `roughdielectric` when roughness² >= 1e-3 (or a
  white mirror for ior 0). The GGX ones are wrapped in `height_correlated`
  (height_correlated.py), which swaps Mitsuba's separable masking for
  glTF's height-correlated one; render.py registers it. Lambertian, mirror
  and metal are two-sided in our renderer, so they are wrapped in Mitsuba's
  `twosided`. The glTF dielectric coat over diffuse, coloured metals
  (Schlick's Fresnel) and thin walls are errors;
- emission: `emissiveFactor x emissiveStrength` = radiance of an `area`
  emitter, which (like ours) emits on the front face only;
- KHR_lights_punctual: point -> `point` (intensity W/sr), directional ->
  `directional` (irradiance W/m^2), spot -> `spot` with a projected falloff
  texture that reproduces glTF's smooth falloff exactly (see `spot_texture`:
  Mitsuba's own falloff is linear in angle and cannot match it);
- camera: the first perspective camera (yfov as `fov` on `fov_axis` y);
- film: box pixel filter (a pixel is the plain mean of its samples);
- path length: our `max_depth` counts bounces (0 sees emitters only, 1 adds
  direct light); Mitsuba's counts path vertices (1 sees emitters only, 2 adds
  direct light), so Mitsuba's is ours + 1.

Anything the converter cannot map exactly (textures, vertex colours, lines,
an unknown light, a BSDF without an exact counterpart) is an error that names the file and the place: a reference
from a silently simplified scene would be worse than none.

Usage: gltf_to_mitsuba.py SCENE.gltf OUT_DIR [--width W] [--height H]
       [--spp N] [--seed S] [--max-depth D]
writes OUT_DIR/scene.xml, OUT_DIR/meshes/*.ply and OUT_DIR/spot*.exr.
Needs numpy (and OpenEXR for scenes with spot lights).
"""

import argparse
import base64
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from exr import write_rgb  # noqa: E402

COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32, 5126: np.float32}
COUNT = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT4": 16}
# Texels along each side of a spot's falloff texture. The falloff band of the
# narrowest bias scene (1.5 deg / 2 deg) then spans ~125 texels, so bilinear
# interpolation changes the spot's power by far less than 0.1 %.
SPOT_TEXELS = 1024
# The spot texture covers the cone up to this × the outer angle, so the
# bilinear footprint of the outermost non-zero texel stays inside the square
# and Mitsuba's own linear ramp (placed beyond the outer angle) never acts.
SPOT_MARGIN = 1.02


class SceneError(Exception):
    """A scene the converter cannot map exactly; the message says where."""


def fail(path, where, what):
    raise SceneError(f"{path}: {where}: {what}")


# ---------------------------------------------------------------- glTF input


def load_buffers(path, gltf):
    base = os.path.dirname(os.path.abspath(path))
    out = []
    for i, b in enumerate(gltf.get("buffers", [])):
        uri = b.get("uri")
        if uri is None:
            fail(path, f"buffers[{i}]", "no uri (binary .glb chunks are not supported; use .gltf)")
        if uri.startswith("data:"):
            out.append(base64.b64decode(uri.split(",", 1)[1]))
        else:
            with open(os.path.join(base, uri), "rb") as f:
                out.append(f.read())
    return out


def accessor(path, gltf, buffers, index):
    a = gltf["accessors"][index]
    view = gltf["bufferViews"][a["bufferView"]]
    dtype = np.dtype(COMPONENT[a["componentType"]]).newbyteorder("<")
    n = COUNT[a["type"]]
    start = view.get("byteOffset", 0) + a.get("byteOffset", 0)
    stride = view.get("byteStride", 0) or dtype.itemsize * n
    if a.get("sparse") is not None:
        fail(path, f"accessors[{index}]", "sparse accessors are not supported")
    raw = buffers[view["buffer"]]
    if stride == dtype.itemsize * n:
        arr = np.frombuffer(raw, dtype=dtype, count=a["count"] * n, offset=start)
    else:
        rows = [np.frombuffer(raw, dtype=dtype, count=n, offset=start + k * stride) for k in range(a["count"])]
        arr = np.concatenate(rows)
    return arr.reshape(a["count"], n) if n > 1 else arr


def quat_matrix(q):
    x, y, z, w = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def node_matrix(node):
    if "matrix" in node:
        return np.array(node["matrix"], dtype=np.float64).reshape(4, 4).T  # glTF is column-major
    m = np.eye(4)
    m[:3, :3] = quat_matrix(node.get("rotation", [0, 0, 0, 1])) @ np.diag(node.get("scale", [1, 1, 1]))
    m[:3, 3] = node.get("translation", [0, 0, 0])
    return m


def walk(gltf):
    """(node index, world matrix) of the default scene's nodes, depth first."""
    scene = gltf["scenes"][gltf.get("scene", 0)]
    stack = [(i, np.eye(4)) for i in reversed(scene["nodes"])]
    while stack:
        i, parent = stack.pop()
        node = gltf["nodes"][i]
        world = parent @ node_matrix(node)
        yield i, world
        for c in reversed(node.get("children", [])):
            stack.append((c, world))


# ------------------------------------------------------------ materials


# Below this alpha = roughness² a lobe is a delta (sl-scene's ALPHA_MIN).
ALPHA_MIN = 1e-3


def material_kind(path, where, m):
    """Our BSDF for a glTF material, by the rule of sl-scene's importer
    (`bsdf_kind` in crates/sl-scene/src/gltf_import/materials.rs and
    `MaterialKind::from_factors`), for the kinds Mitsuba can render exactly;
    any other is an error naming the material."""
    pbr = m.get("pbrMetallicRoughness", {})
    ext = m.get("extensions", {})
    metallic = pbr.get("metallicFactor", 1.0)
    roughness = pbr.get("roughnessFactor", 1.0)
    transmission = ext.get("KHR_materials_transmission", {}).get("transmissionFactor", 0.0)
    ior = ext.get("KHR_materials_ior", {}).get("ior", 1.5)
    base = pbr.get("baseColorFactor", [1, 1, 1, 1])[:3]
    for name, v in (("metallicFactor", metallic), ("roughnessFactor", roughness)):
        if not 0.0 <= v <= 1.0:
            fail(path, where, f"{name} {v} is outside [0, 1]")
    alpha = roughness * roughness
    params = f"metallic {metallic}, roughness {roughness}, base colour {base}"
    # KHR_materials_volume's thicknessFactor defaults to 0: thin-walled.
    thin = ext.get("KHR_materials_volume", {}).get("thicknessFactor", 0.0) == 0.0
    if thin and transmission > 0.0 and metallic < 0.5:
        if ior == 0.0:
            return ("mirror", [1.0, 1.0, 1.0])
        fail(path, where, "thin-walled transmission (no KHR_materials_volume) has no exact Mitsuba "
             "counterpart here (Mitsuba's thindielectric sums the pane's inner reflections, and has no "
             "diffuse base or rough transmission)")
    if not thin and transmission * (1.0 - metallic) >= 0.5:
        if ior == 0.0:
            return ("mirror", [1.0, 1.0, 1.0])
        if transmission < 1.0 or metallic > 0.0:
            fail(path, where, f"{params}, transmission {transmission}: our importer approximates it (see its "
                 "note); only transmission 1, metallic 0 converts")
        if alpha >= ALPHA_MIN:
            return ("rough_dielectric", (ior, alpha))
        return ("dielectric", ior)
    if transmission > 0.0 and metallic < 1.0:
        fail(path, where, f"transmission {transmission} below 0.5 with a volume, or under metallic {metallic} "
             "(ignored by our importer), is not converted")
    if metallic == 0.0 and roughness == 1.0:
        return ("lambertian", base)
    if metallic == 1.0 and alpha < ALPHA_MIN:
        if alpha > 0.0 and base != [1.0, 1.0, 1.0]:
            fail(path, where, f"{params}: a coloured metal this smooth is our mirror without Schlick's rise")
        return ("mirror", base)
    if metallic == 1.0 and list(base) == [1.0, 1.0, 1.0]:
        # Schlick with F0 = 1 is 1 at every angle: GGX alone, as Mitsuba's
        # roughconductor with material "none" (Fresnel 1), masking swapped.
        return ("white_metal", alpha)
    fail(path, where, f"{params}: the glTF metallic-roughness BSDF has no exact Mitsuba counterpart but for a "
         "white metal (metallic 1, base colour 1). A coloured metal's Schlick Fresnel is not Mitsuba's "
         "conductor Fresnel, and the dielectric coat over diffuse is not its plastic/principled.")


def check_material(path, i, m):
    pbr = m.get("pbrMetallicRoughness", {})
    where = f"materials[{i}] ({m.get('name', '')})"
    for key in ("baseColorTexture", "metallicRoughnessTexture"):
        if key in pbr:
            fail(path, where, f"{key} is not supported by the converter (bake it into the factor)")
    for key in ("normalTexture", "emissiveTexture"):
        if key in m:
            fail(path, where, f"{key} is not supported by the converter")
    if m.get("alphaMode", "OPAQUE") != "OPAQUE":
        fail(path, where, f"alphaMode {m['alphaMode']} is not supported by the converter")
    ext = m.get("extensions", {})
    known = {
        "KHR_materials_emissive_strength",
        "KHR_materials_transmission",
        "KHR_materials_ior",
        "KHR_materials_volume",
    }
    for key in ext:
        if key not in known:
            fail(path, where, f"extension {key} is not supported by the converter")
    vol = ext.get("KHR_materials_volume", {})
    if vol.get("attenuationDistance") is not None:
        fail(path, where, "KHR_materials_volume attenuation is not supported by the converter")


def rgb(v):
    return ", ".join(f"{float(x):.9g}" for x in v)


def microfacet_xml(plugin, alpha, nested, outer, attrs, indent):
    """Mitsuba's GGX `plugin` (with the `nested` parameter lines) inside
    `height_correlated` (the glTF masking, height_correlated.py; with the
    `outer` lines and `attrs` on its tag), or alone for `outer` None."""
    pad = " " * indent
    if outer is None:  # Mitsuba's own masking: the plugin alone
        lines = [f'<bsdf type="{plugin}"{attrs}>', '    <string name="distribution" value="ggx"/>',
                 f'    <float name="alpha" value="{alpha:.9g}"/>']
        lines += [f"    {e}" for e in nested] + ["</bsdf>"]
        return "".join(f"{pad}{line}\n" for line in lines)
    lines = [f'<bsdf type="height_correlated"{attrs}>', f'    <float name="alpha" value="{alpha:.9g}"/>']
    lines += [f"    {e}" for e in outer]
    lines += [f'    <bsdf type="{plugin}" name="nested">', '        <string name="distribution" value="ggx"/>',
              f'        <float name="alpha" value="{alpha:.9g}"/>']
    lines += [f"        {e}" for e in nested]
    lines += ["    </bsdf>", "</bsdf>"]
    return "".join(f"{pad}{line}\n" for line in lines)


def bsdf_xml(kind, ident, masking="height-correlated"):
    """Mitsuba's BSDF for one of `material_kind`'s kinds; `masking`
    "separable" leaves the GGX ones with Mitsuba's own masking."""
    name, param = kind
    separable = masking == "separable"
    if name == "lambertian":
        return (
            f'    <bsdf type="twosided" id="{ident}">\n'
            f'        <bsdf type="diffuse"><rgb name="reflectance" value="{rgb(param)}"/></bsdf>\n'
            f"    </bsdf>\n"
        )
    if name == "mirror":
        return (
            f'    <bsdf type="twosided" id="{ident}">\n'
            f'        <bsdf type="conductor">\n'
            f'            <string name="material" value="none"/>\n'
            f'            <rgb name="specular_reflectance" value="{rgb(param)}"/>\n'
            f"        </bsdf>\n"
            f"    </bsdf>\n"
        )
    if name == "white_metal":
        # Two-sided, as ours; material "none" is Fresnel 1.
        nested = ['<string name="material" value="none"/>']
        return (
            f'    <bsdf type="twosided" id="{ident}">\n'
            + microfacet_xml("roughconductor", param, nested, None if separable else [], "", 8)
            + "    </bsdf>\n"
        )
    if name == "rough_dielectric":
        ior, alpha = param
        nested = [f'<float name="int_ior" value="{ior:.9g}"/>', '<float name="ext_ior" value="1"/>']
        outer = [f'<float name="eta" value="{ior:.9g}"/>']
        return microfacet_xml("roughdielectric", alpha, nested, None if separable else outer, f' id="{ident}"', 4)
    return (
        f'    <bsdf type="dielectric" id="{ident}">\n'
        f'        <float name="int_ior" value="{param:.9g}"/>\n'
        f'        <float name="ext_ior" value="1"/>\n'
        f"    </bsdf>\n"
    )


def emission(m):
    strength = m.get("extensions", {}).get("KHR_materials_emissive_strength", {}).get("emissiveStrength", 1.0)
    e = [c * strength for c in m.get("emissiveFactor", [0, 0, 0])]
    return e if any(c > 0 for c in e) else None


# ---------------------------------------------------------------- meshes


def write_ply(file, positions, normals, faces):
    header = (
        "ply\nformat binary_little_endian 1.0\n"
        f"element vertex {len(positions)}\n"
        "property float x\nproperty float y\nproperty float z\n"
        + ("property float nx\nproperty float ny\nproperty float nz\n" if normals is not None else "")
        + f"element face {len(faces)}\n"
        "property list uchar uint vertex_indices\nend_header\n"
    )
    verts = positions if normals is None else np.hstack([positions, normals])
    face_rec = np.zeros(len(faces), dtype=[("n", "u1"), ("i", "<u4", 3)])
    face_rec["n"] = 3
    face_rec["i"] = faces
    tmp = file + ".tmp"
    with open(tmp, "wb") as f:
        f.write(header.encode("ascii"))
        f.write(np.ascontiguousarray(verts, dtype="<f4").tobytes())
        f.write(face_rec.tobytes())
    os.replace(tmp, file)


def primitive_geometry(path, gltf, buffers, world, where, prim):
    if prim.get("mode", 4) != 4:
        fail(path, where, f"mode {prim['mode']} is not triangles")
    attrs = prim["attributes"]
    for key in attrs:
        if key.startswith("COLOR_"):
            fail(path, where, f"{key} (vertex colours) is not supported by the converter")
    pos = accessor(path, gltf, buffers, attrs["POSITION"]).astype(np.float64)
    if "indices" in prim:
        faces = accessor(path, gltf, buffers, prim["indices"]).astype(np.int64).reshape(-1, 3)
    else:
        faces = np.arange(len(pos)).reshape(-1, 3)
    lin = world[:3, :3]
    pos_w = pos @ lin.T + world[:3, 3]
    normals_w = None
    if "NORMAL" in attrs:
        nrm = accessor(path, gltf, buffers, attrs["NORMAL"]).astype(np.float64)
        normals_w = nrm @ np.linalg.inv(lin)  # inverse transpose, applied to rows
        normals_w /= np.linalg.norm(normals_w, axis=1, keepdims=True)
    if np.linalg.det(lin) < 0:
        faces = faces[:, [0, 2, 1]]
    return pos_w, normals_w, faces


def check_emitter_normals(path, where, pos, normals, faces):
    """An area emitter shines on its shading normal's side in Mitsuba and on
    the winding's side in ours: they must agree."""
    if normals is None:
        return
    ng = np.cross(pos[faces[:, 1]] - pos[faces[:, 0]], pos[faces[:, 2]] - pos[faces[:, 0]])
    ns = normals[faces].sum(axis=1)
    if np.any(np.einsum("ij,ij->i", ng, ns) <= 0):
        fail(path, where, "an emissive triangle's vertex normals disagree with its winding")


# ---------------------------------------------------------------- lights


def versine(theta):
    """1 - cos(theta) without cancellation (as sl-scene's `versine_of_angle`)."""
    return 2.0 * math.sin(0.5 * theta) ** 2


def spot_falloff_table(inner, outer, cutoff, n):
    """glTF's smooth falloff sampled at the texel centres of Mitsuba's spot
    projection, whose uv is 0.5 + 0.5·(x/z, y/z)/tan(cutoff) in the light's
    frame. glTF: t = clamp((cos θ − cos outer) / max(0.001, cos inner −
    cos outer), 0, 1), falloff t² — in versines, as our renderer computes it."""
    c = (np.arange(n) + 0.5) / n * 2.0 - 1.0
    tan_theta = np.hypot(c[None, :], c[:, None]) * math.tan(cutoff)
    theta = np.arctan(tan_theta)
    vers = 2.0 * np.sin(0.5 * theta) ** 2
    scale = 1.0 / max(0.001, versine(outer) - versine(inner))
    t = np.clip((versine(outer) - vers) * scale, 0.0, 1.0)
    return (t * t).astype(np.float32)


def look_at_xml(origin, target, up, indent):
    return (
        f'{indent}<transform name="to_world">\n'
        f'{indent}    <lookat origin="{rgb(origin)}" target="{rgb(target)}" up="{rgb(up)}"/>\n'
        f"{indent}</transform>\n"
    )


def any_perpendicular(d):
    a = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    p = np.cross(d, a)
    return p / np.linalg.norm(p)


def light_xml(path, out_dir, light, world, index):
    where = f"KHR_lights_punctual lights[{index}] ({light.get('name', '')})"
    kind = light.get("type")
    color = np.array(light.get("color", [1, 1, 1]), dtype=np.float64)
    intensity = color * light.get("intensity", 1.0)
    pos = world[:3, 3]
    d = world[:3, :3] @ np.array([0.0, 0.0, -1.0])  # lights shine down local -Z
    d /= np.linalg.norm(d)
    if light.get("range") is not None:
        fail(path, where, "range is not supported (the renderer ignores it; remove it)")
    if kind == "point":
        return (
            '    <emitter type="point">\n'
            f'        <point name="position" value="{rgb(pos)}"/>\n'
            f'        <rgb name="intensity" value="{rgb(intensity)}"/>\n'
            "    </emitter>\n"
        )
    if kind == "directional":
        return (
            '    <emitter type="directional">\n'
            f'        <vector name="direction" value="{rgb(d)}"/>\n'
            f'        <rgb name="irradiance" value="{rgb(intensity)}"/>\n'
            "    </emitter>\n"
        )
    if kind == "spot":
        spot = light.get("spot", {})
        inner = spot.get("innerConeAngle", 0.0)
        outer = spot.get("outerConeAngle", math.pi / 4)
        cutoff = min(outer * SPOT_MARGIN, 0.5 * (outer + 0.5 * math.pi))
        name = f"spot{index}.exr"
        table = spot_falloff_table(inner, outer, cutoff, SPOT_TEXELS)
        write_rgb(os.path.join(out_dir, name), np.repeat(table[:, :, None], 3, axis=2))
        # Mitsuba's linear ramp runs from beam_width to cutoff_angle, both
        # beyond glTF's outer cone where the texture is already 0: within the
        # cone the texture alone shapes the beam.
        return (
            '    <emitter type="spot">\n'
            + look_at_xml(pos, pos + d, any_perpendicular(d), "        ")
            + f'        <rgb name="intensity" value="{rgb(intensity)}"/>\n'
            f'        <float name="cutoff_angle" value="{math.degrees(cutoff):.12g}"/>\n'
            f'        <float name="beam_width" value="{math.degrees(0.5 * (outer + cutoff)):.12g}"/>\n'
            '        <texture type="bitmap" name="texture">\n'
            f'            <string name="filename" value="{name}"/>\n'
            '            <boolean name="raw" value="true"/>\n'
            '            <string name="wrap_mode" value="clamp"/>\n'
            "        </texture>\n"
            "    </emitter>\n"
        )
    fail(path, where, f"light type {kind!r} is not supported")


# ---------------------------------------------------------------- camera


def camera_xml(path, gltf, world, cam_index, opts):
    cam = gltf["cameras"][cam_index]
    if cam.get("type") != "perspective":
        fail(path, f"cameras[{cam_index}]", f"type {cam.get('type')!r}: only perspective cameras are supported")
    yfov = cam["perspective"]["yfov"]
    eye = world[:3, 3]
    forward = world[:3, :3] @ np.array([0.0, 0.0, -1.0])
    up = world[:3, :3] @ np.array([0.0, 1.0, 0.0])
    return (
        '    <sensor type="perspective">\n'
        '        <string name="fov_axis" value="y"/>\n'
        f'        <float name="fov" value="{math.degrees(yfov):.12g}"/>\n'
        # Our camera has no near plane; Mitsuba's default 0.01 m would cut.
        '        <float name="near_clip" value="0.0001"/>\n'
        '        <float name="far_clip" value="100000"/>\n'
        + look_at_xml(eye, eye + forward / np.linalg.norm(forward), up / np.linalg.norm(up), "        ")
        + '        <sampler type="independent">\n'
        f'            <integer name="sample_count" value="{opts.spp}"/>\n'
        f'            <integer name="seed" value="{opts.seed}"/>\n'
        "        </sampler>\n"
        '        <film type="hdrfilm">\n'
        f'            <integer name="width" value="{opts.width}"/>\n'
        f'            <integer name="height" value="{opts.height}"/>\n'
        '            <string name="pixel_format" value="rgb"/>\n'
        '            <string name="component_format" value="float32"/>\n'
        '            <rfilter type="box"/>\n'
        "        </film>\n"
        "    </sensor>\n"
    )


# ---------------------------------------------------------------- scene


def convert(path, out_dir, opts):
    with open(path) as f:
        gltf = json.load(f)
    if gltf.get("textures"):
        fail(path, "textures", "textures are not supported by the converter")
    buffers = load_buffers(path, gltf)
    os.makedirs(os.path.join(out_dir, "meshes"), exist_ok=True)
    materials = gltf.get("materials", [])
    for i, m in enumerate(materials):
        check_material(path, i, m)
    lights = gltf.get("extensions", {}).get("KHR_lights_punctual", {}).get("lights", [])

    parts = [
        '<?xml version="1.0" encoding="utf-8"?>\n',
        f"<!-- Converted from {os.path.basename(path)} by scripts/mitsuba/gltf_to_mitsuba.py -->\n",
        '<scene version="3.0.0">\n',
        '    <integrator type="path">\n',
        # Ours counts bounces, Mitsuba path vertices: see the module doc.
        f'        <integer name="max_depth" value="{opts.max_depth + 1}"/>\n',
        "    </integrator>\n",
    ]
    for i, m in enumerate(materials):
        where = f"materials[{i}] ({m.get('name', '')})"
        parts.append(bsdf_xml(material_kind(path, where, m), f"mat{i}", getattr(opts, "masking", "height-correlated")))
    parts.append(bsdf_xml(("lambertian", [1.0, 1.0, 1.0]), "mat_default"))

    camera = None
    shapes = 0
    for node_index, world in walk(gltf):
        node = gltf["nodes"][node_index]
        if "camera" in node and camera is None:
            camera = camera_xml(path, gltf, world, node["camera"], opts)
        light_ref = node.get("extensions", {}).get("KHR_lights_punctual", {}).get("light")
        if light_ref is not None:
            parts.append(light_xml(path, out_dir, lights[light_ref], world, light_ref))
        if "mesh" not in node:
            continue
        for p, prim in enumerate(gltf["meshes"][node["mesh"]]["primitives"]):
            where = f"nodes[{node_index}] meshes[{node['mesh']}].primitives[{p}]"
            pos, nrm, faces = primitive_geometry(path, gltf, buffers, world, where, prim)
            mat = prim.get("material")
            name = f"meshes/shape{shapes}.ply"
            write_ply(os.path.join(out_dir, name), pos, nrm, faces)
            shapes += 1
            parts.append('    <shape type="ply">\n')
            parts.append(f'        <string name="filename" value="{name}"/>\n')
            parts.append(f'        <ref id="{"mat_default" if mat is None else f"mat{mat}"}"/>\n')
            le = None if mat is None else emission(materials[mat])
            if le is not None:
                check_emitter_normals(path, where, pos, nrm, faces)
                parts.append(f'        <emitter type="area"><rgb name="radiance" value="{rgb(le)}"/></emitter>\n')
            parts.append("    </shape>\n")
    if camera is None:
        fail(path, "nodes", "no node with a camera (the converter needs the scene's camera)")
    parts.append(camera)
    parts.append("</scene>\n")
    xml = os.path.join(out_dir, "scene.xml")
    with open(xml + ".tmp", "w") as f:
        f.write("".join(parts))
    os.replace(xml + ".tmp", xml)
    return xml


def main(argv):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scene", help="a .gltf file")
    ap.add_argument("out_dir")
    ap.add_argument("--width", type=int, default=64)
    ap.add_argument("--height", type=int, default=48)
    ap.add_argument("--spp", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--max-depth", type=int, default=16, help="our max_depth (bounces)")
    ap.add_argument("--masking", choices=["height-correlated", "separable"], default="height-correlated",
                    help="GGX masking: glTF's (default) or Mitsuba's own")
    opts = ap.parse_args(argv)
    try:
        print(convert(opts.scene, opts.out_dir, opts))
    except (SceneError, OSError, KeyError, json.JSONDecodeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
