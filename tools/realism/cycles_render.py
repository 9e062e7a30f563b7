# Blender Cycles renders of a scene written by `testbed export-scene` (.gltf), set up to
# show what the testbed's photoreal mode shows (tools/realism_bench.sh, sim/README_photoreal.md
# "Realism benchmark"). Run inside Blender:
#
#   blender -b --factory-startup --python tools/realism/cycles_render.py -- \
#       --gltf S.gltf --out-dir D --label NAME --renderer cycles --samples 1,4,16 \
#       --seed 0 --threads 2 --runs RUNS.tsv
#
# Appends one line per render to RUNS.tsv: label, renderer, samples, wall s, CPU s, png.
# What is matched (from the glTF and its testbed extras, scenes[0].extras):
#   - camera: the exact intrinsics in the camera's extras (focal length, principal point
#     as lens shift, resolution); pixel filter a 1-pixel box (the testbed averages
#     stratified samples over the pixel);
#   - lights: `testbed_lights` (the path tracer's own list, 16 numbers a light: kind
#     0 directional / 1 point / 2 square, position, direction to the light, half edges u v,
#     linear RGB radiance): a square light is a one-sided emissive quad of that radiance
#     (Cycles emission strength = radiance) that casts no shadow (the testbed's square lights
#     are not in its occlusion scene); a directional light is a sun of angle 0 whose
#     strength is the irradiance (Cycles: sun strength = W/m^2 at normal incidence); the
#     importer's KHR_lights_punctual lamps are removed;
#   - environment: `testbed_environment_profile` (linear RGB radiance at elevations -90..90
#     degrees in 1-degree steps; the testbed's environments depend on elevation only) as an
#     equirectangular world map; camera rays that miss see `testbed_background_linear`;
#   - materials: the importer's Principled BSDF replaced by the testbed's BSDF in Cycles
#     nodes (Lambert diffuse + Principled's GGX lobe, F0 = 0.04, metallic mix; testbed_bsdf):
#     Cycles' Principled diffuse (Disney, with retro-reflection) rendered vertical faces
#     under the sky 30 % brighter than the testbed's Lambert;
#   - integrator: `testbed_max_bounces` bounces, indirect clamp `testbed_clamp_indirect`,
#     no glossy filter, no adaptive sampling, no denoiser, light threshold 0;
#   - colour: Standard view transform (not Filmic), sRGB display, no look, no dither,
#     8-bit PNG: linear radiance -> sRGB as the testbed writes it.
import argparse
import json
import math
import os
import sys
import time

import bpy
import numpy as np

# Debian 12's Blender 3.4.1 glTF importer uses np.bool, which numpy 1.24 (Debian's) removed.
if "bool" not in np.__dict__:
    np.bool = np.bool_


def parse_args():
    argv = sys.argv[sys.argv.index("--") + 1:] if "--" in sys.argv else []
    p = argparse.ArgumentParser(description="Cycles renders of a testbed export-scene glTF")
    p.add_argument("--gltf", required=True)
    p.add_argument("--out-dir", required=True)
    p.add_argument("--label", required=True)
    p.add_argument("--renderer", default="cycles", help="name in RUNS.tsv (cycles, cycles_ref)")
    p.add_argument("--samples", default="16", help="comma-separated sample counts")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--threads", type=int, default=2)
    p.add_argument("--runs", required=True, help="TSV to append to")
    p.add_argument("--no-warmup", action="store_true")
    return p.parse_args(argv)


def scene_extras(gltf_path):
    with open(gltf_path) as f:
        g = json.load(f)
    extras = g["scenes"][g.get("scene", 0)].get("extras", {})
    for key in ("testbed_lights", "testbed_environment_profile", "testbed_background_linear"):
        if key not in extras:
            sys.exit(f"{gltf_path}: scenes[0].extras has no {key} (export with a newer testbed)")
    cams = g.get("cameras", [])
    if len(cams) != 1:
        sys.exit(f"{gltf_path}: {len(cams)} cameras; export one with --camera N")
    return extras, cams[0]["extras"]


def setup_camera(k):
    cams = [o for o in bpy.context.scene.objects if o.type == "CAMERA"]
    cam = cams[0]
    bpy.context.scene.camera = cam
    w, h = int(k["width"]), int(k["height"])
    r = bpy.context.scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = w, h, 100
    r.pixel_aspect_x = 1.0
    r.pixel_aspect_y = k["fx"] / k["fy"]  # 1 for square pixels
    d = cam.data
    d.type = "PERSP"
    d.lens_unit = "MILLIMETERS"
    d.sensor_fit = "HORIZONTAL"
    d.sensor_width = 36.0
    d.lens = k["fx"] / w * 36.0
    # Testbed pixel centres are at integers, Blender's at +0.5; shifts are in units of the
    # larger image side, y up.
    m = max(w, h)
    d.shift_x = (k["cx"] - (w / 2 - 0.5)) / m
    d.shift_y = ((h / 2 - 0.5) - k["cy"]) / m
    d.clip_start, d.clip_end = 0.01, 100.0


def setup_world(extras):
    prof = np.asarray(extras["testbed_environment_profile"], dtype=np.float64).reshape(-1, 3)
    n = prof.shape[0]
    elev_deg = np.linspace(-90.0, 90.0, n)
    H, W = 360, 16
    # Blender image rows run bottom (v = 0, nadir) to top; equirectangular v = elevation / pi + 0.5.
    v = (np.arange(H) + 0.5) / H
    e = (v - 0.5) * 180.0
    rows = np.stack([np.interp(e, elev_deg, prof[:, c]) for c in range(3)], axis=1)
    px = np.ones((H, W, 4), dtype=np.float32)
    px[:, :, :3] = rows[:, None, :]
    img = bpy.data.images.new("testbed_environment", W, H, alpha=True, float_buffer=True)
    img.pixels.foreach_set(px.ravel())
    img.pack()
    world = bpy.data.worlds.new("testbed_world")
    bpy.context.scene.world = world
    world.use_nodes = True
    nt = world.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputWorld")
    env = nt.nodes.new("ShaderNodeTexEnvironment")
    env.image = img
    env.interpolation = "Linear"
    env.projection = "EQUIRECTANGULAR"
    bg_env = nt.nodes.new("ShaderNodeBackground")
    bg_env.inputs["Strength"].default_value = 1.0
    nt.links.new(env.outputs["Color"], bg_env.inputs["Color"])
    bg_cam = nt.nodes.new("ShaderNodeBackground")
    b = extras["testbed_background_linear"]
    bg_cam.inputs["Color"].default_value = (b[0], b[1], b[2], 1.0)
    bg_cam.inputs["Strength"].default_value = 1.0
    lp = nt.nodes.new("ShaderNodeLightPath")
    mix = nt.nodes.new("ShaderNodeMixShader")
    nt.links.new(lp.outputs["Is Camera Ray"], mix.inputs["Fac"])
    nt.links.new(bg_env.outputs["Background"], mix.inputs[1])
    nt.links.new(bg_cam.outputs["Background"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    world.cycles.sampling_method = "MANUAL"
    world.cycles.sample_map_resolution = 256


def emission_material(name, radiance):
    strength = max(radiance)
    mat = bpy.data.materials.new(name)
    mat.use_nodes = True
    nt = mat.node_tree
    nt.nodes.clear()
    out = nt.nodes.new("ShaderNodeOutputMaterial")
    em = nt.nodes.new("ShaderNodeEmission")
    em.inputs["Color"].default_value = (radiance[0] / strength, radiance[1] / strength,
                                        radiance[2] / strength, 1.0)
    em.inputs["Strength"].default_value = strength
    black = nt.nodes.new("ShaderNodeEmission")
    black.inputs["Strength"].default_value = 0.0
    geo = nt.nodes.new("ShaderNodeNewGeometry")
    mix = nt.nodes.new("ShaderNodeMixShader")  # back face: black, emits nothing (one-sided)
    nt.links.new(geo.outputs["Backfacing"], mix.inputs["Fac"])
    nt.links.new(em.outputs["Emission"], mix.inputs[1])
    nt.links.new(black.outputs["Emission"], mix.inputs[2])
    nt.links.new(mix.outputs["Shader"], out.inputs["Surface"])
    return mat


def setup_lights(extras):
    for o in [o for o in bpy.context.scene.objects if o.type == "LIGHT"]:
        bpy.data.objects.remove(o, do_unlink=True)
    vals = extras["testbed_lights"]
    if len(vals) % 16:
        sys.exit("testbed_lights: not a multiple of 16 numbers")
    for k in range(len(vals) // 16):
        v = vals[16 * k:16 * k + 16]
        kind = int(round(v[0]))
        pos, to_light, eu, ev, rad = v[1:4], v[4:7], v[7:10], v[10:13], v[13:16]
        if max(rad) <= 0:
            continue
        if kind == 0:
            sun = bpy.data.lights.new(f"testbed_sun{k}", type="SUN")
            sun.energy = max(rad)
            sun.color = tuple(c / max(rad) for c in rad)
            sun.angle = 0.0
            obj = bpy.data.objects.new(f"testbed_sun{k}", sun)
            # A sun shines along its local -z: point -z away from to_light.
            from mathutils import Vector
            obj.rotation_mode = "QUATERNION"
            obj.rotation_quaternion = Vector(to_light).to_track_quat("Z", "Y")
            bpy.context.scene.collection.objects.link(obj)
        elif kind == 2:
            c = np.asarray(pos)
            u, w = np.asarray(eu), np.asarray(ev)
            corners = [c - u - w, c + u - w, c + u + w, c - u + w]  # CCW about u x v
            mesh = bpy.data.meshes.new(f"testbed_area{k}")
            mesh.from_pydata([tuple(p) for p in corners], [], [(0, 1, 2, 3)])
            mesh.update()
            mesh.materials.append(emission_material(f"testbed_area{k}", rad))
            obj = bpy.data.objects.new(f"testbed_area{k}", mesh)
            obj.visible_shadow = False
            bpy.context.scene.collection.objects.link(obj)
        else:
            sys.exit("testbed_lights: point lights (light_size_m 0) are not mapped; export with "
                     "square lights")


def principled(nt, base, base_src, rough_src, roughness, metallic):
    """A Principled BSDF reduced to its GGX specular lobe (Fresnel per microfacet, as the
    testbed's): black base colour for the dielectric lobe (F0 = 0.08 x specular 0.5 = 0.04),
    metallic 1 with the base colour for the metal."""
    p = nt.nodes.new("ShaderNodeBsdfPrincipled")
    p.distribution = "GGX"
    for name, value in (("Specular", 0.5), ("Specular Tint", 0.0), ("Sheen", 0.0),
                        ("Clearcoat", 0.0), ("Subsurface", 0.0), ("Transmission", 0.0),
                        ("Anisotropic", 0.0), ("Metallic", metallic)):
        p.inputs[name].default_value = value
    if metallic == 0.0:
        p.inputs["Base Color"].default_value = (0, 0, 0, 1)
    elif base_src is not None:
        nt.links.new(base_src, p.inputs["Base Color"])
    else:
        p.inputs["Base Color"].default_value = base
    if rough_src is not None:
        nt.links.new(rough_src, p.inputs["Roughness"])
    else:
        p.inputs["Roughness"].default_value = roughness
    return p


def testbed_bsdf(mat):
    """Replaces the importer's Principled BSDF by the testbed's metallic-roughness model
    (sim/path_tracer.cc) in Cycles nodes: metallic mixes a dielectric, Lambert diffuse
    (Diffuse BSDF, roughness 0: no Oren-Nayar, no Principled retro-reflection) plus the GGX
    specular lobe of F0 = 0.04, with a metal, the GGX lobe with the base colour as F0. The
    testbed weights its diffuse by (1 - F(n.wo)) (1 - F(n.wi)); here the diffuse colour is
    the base colour x (1 - F(n.wo)) (Fresnel node, IOR 1.5) x the cosine-weighted
    hemispherical mean of 1 - F(n.wi) for Schlick F0 = 0.04, 1 - (0.04 + 0.96 / 21) = 0.9143.
    (A first version weighted a white GGX Glossy BSDF by F(n.wo): at grazing views it
    mirrored the sky far more than a rough microfacet lobe does; the table top was 20 grey
    levels brighter than the testbed's.)"""
    nt = mat.node_tree
    for node in list(nt.nodes):
        if node.type != "BSDF_PRINCIPLED":
            continue
        base = node.inputs["Base Color"]
        out_links = [l.to_socket for l in node.outputs["BSDF"].links]
        def source(sock):  # the linked output feeding an input, or None
            return sock.links[0].from_socket if sock.is_linked else None
        base_src = source(base)
        metal_src, rough_src = source(node.inputs["Metallic"]), source(node.inputs["Roughness"])
        metallic = node.inputs["Metallic"].default_value
        roughness = node.inputs["Roughness"].default_value
        base_value = tuple(base.default_value)
        fres = nt.nodes.new("ShaderNodeFresnel")
        fres.inputs["IOR"].default_value = 1.5
        one_minus = nt.nodes.new("ShaderNodeMath")
        one_minus.operation = "SUBTRACT"
        one_minus.inputs[0].default_value = 1.0
        nt.links.new(fres.outputs["Fac"], one_minus.inputs[1])
        weight = nt.nodes.new("ShaderNodeMath")
        weight.operation = "MULTIPLY"
        weight.inputs[1].default_value = 0.9143
        nt.links.new(one_minus.outputs["Value"], weight.inputs[0])
        tint = nt.nodes.new("ShaderNodeMixRGB")
        tint.blend_type = "MULTIPLY"
        tint.inputs["Fac"].default_value = 1.0
        if base_src is not None:
            nt.links.new(base_src, tint.inputs["Color1"])
        else:
            tint.inputs["Color1"].default_value = base_value
        nt.links.new(weight.outputs["Value"], tint.inputs["Color2"])
        diff = nt.nodes.new("ShaderNodeBsdfDiffuse")
        diff.inputs["Roughness"].default_value = 0.0
        nt.links.new(tint.outputs["Color"], diff.inputs["Color"])
        spec = principled(nt, base_value, base_src, rough_src, roughness, 0.0)
        dielectric = nt.nodes.new("ShaderNodeAddShader")
        nt.links.new(diff.outputs["BSDF"], dielectric.inputs[0])
        nt.links.new(spec.outputs["BSDF"], dielectric.inputs[1])
        metal = principled(nt, base_value, base_src, rough_src, roughness, 1.0)
        mix = nt.nodes.new("ShaderNodeMixShader")
        if metal_src is not None:
            nt.links.new(metal_src, mix.inputs["Fac"])
        else:
            mix.inputs["Fac"].default_value = metallic
        nt.links.new(dielectric.outputs["Shader"], mix.inputs[1])
        nt.links.new(metal.outputs["BSDF"], mix.inputs[2])
        for sock in out_links:
            nt.links.new(mix.outputs["Shader"], sock)
        nt.nodes.remove(node)


def setup_materials():
    for mat in list(bpy.data.materials):
        if mat.use_nodes and not mat.name.startswith("testbed_area"):
            testbed_bsdf(mat)


def setup_render(extras, threads, seed):
    s = bpy.context.scene
    s.render.engine = "CYCLES"
    c = s.cycles
    c.device = "CPU"
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.seed = seed
    c.pixel_filter_type = "BOX"
    c.filter_width = 1.0
    nb = int(extras.get("testbed_max_bounces", [4])[0])
    c.max_bounces = nb
    c.diffuse_bounces = nb
    c.glossy_bounces = nb
    c.transmission_bounces = nb
    c.transparent_max_bounces = nb
    c.volume_bounces = 0
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = float(extras.get("testbed_clamp_indirect", [16.0])[0])
    c.blur_glossy = 0.0
    c.caustics_reflective = True
    c.caustics_refractive = True
    c.light_sampling_threshold = 0.0
    c.use_animated_seed = False
    s.render.threads_mode = "FIXED"
    s.render.threads = threads
    s.render.use_persistent_data = False
    s.render.film_transparent = False
    s.render.dither_intensity = 0.0
    s.view_settings.view_transform = "Standard"
    s.view_settings.look = "None"
    s.view_settings.exposure = 0.0
    s.view_settings.gamma = 1.0
    s.display_settings.display_device = "sRGB"
    s.sequencer_colorspace_settings.name = "sRGB"
    s.render.image_settings.file_format = "PNG"
    s.render.image_settings.color_mode = "RGB"
    s.render.image_settings.color_depth = "8"
    s.render.image_settings.compression = 15


def main():
    a = parse_args()
    extras, intrinsics = scene_extras(a.gltf)
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=os.path.abspath(a.gltf))
    setup_camera(intrinsics)
    setup_world(extras)
    setup_lights(extras)
    setup_materials()
    setup_render(extras, a.threads, a.seed)
    os.makedirs(a.out_dir, exist_ok=True)
    s = bpy.context.scene
    if not a.no_warmup:  # images, kernels and caches loaded before the timed renders
        s.cycles.samples = 1
        s.render.filepath = os.path.join(a.out_dir, f"{a.label}_{a.renderer}_warmup.png")
        bpy.ops.render.render(write_still=True)
    for n in [int(x) for x in a.samples.split(",") if x]:
        s.cycles.samples = n
        path = os.path.abspath(os.path.join(a.out_dir, f"{a.label}_{a.renderer}_s{n}.png"))
        s.render.filepath = path
        t0, c0 = time.perf_counter(), time.process_time()
        bpy.ops.render.render(write_still=True)
        wall, cpu = time.perf_counter() - t0, time.process_time() - c0
        with open(a.runs, "a") as f:
            f.write(f"{a.label}\t{a.renderer}\t{n}\t{wall:.4f}\t{cpu:.4f}\t{path}\n")
        print(f"realism: {a.label} {a.renderer} {n} samples: {wall:.2f} s wall, {cpu:.2f} s CPU",
              flush=True)


main()
