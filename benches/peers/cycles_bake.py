"""Blender Cycles' bake of a kiln atlas: diffuse irradiance E (W/m^2) in kiln's texels.

Imports the light-mapped .glb that `kiln bake` writes (kiln's atlas UVs are its TEXCOORD_1),
makes its materials what kiln reads from the glTF and bakes Cycles' DIFFUSE pass, direct +
indirect, without the colour, on the CPU, into one float image of the atlas's size:

- Every surface becomes a pure Lambertian Diffuse BSDF of its baseColorFactor (the glTF
  importer's Principled BSDF would add a specular layer, IOR 1.5, that kiln does not have).
- The emitter keeps its radiance emissiveFactor x emissiveStrength (glTF's 1:1 radiometric
  value; Cycles' emission strength is radiance in the same units) but emits from its front
  face only, as kiln's single-sided emissive material does: Cycles' emission is two-sided,
  and the back of the Cornell light would light the ceiling 0.5 mm above it.
- No world light, no clamping, no denoiser, no adaptive sampling, 1024 bounces (kiln's paths
  end by Russian roulette only), fixed seed.
- The DIFFUSE bake without colour is the diffuse BSDF's reflected radiance divided by its
  albedo: (albedo E / pi) / albedo = E / pi. Times pi, it is kiln's irradiance.

Blender's images run bottom-up and its importer flips V (v = 1 - v_glTF), so the baked rows,
read top-down, are kiln's EXR rows.
"""

import math
import time

import numpy as np

import bpy


def load(glb):
    """A fresh Blender scene holding `glb`, its materials rebuilt as kiln reads them; the
    mesh objects."""
    bpy.ops.wm.read_factory_settings(use_empty=True)
    bpy.ops.import_scene.gltf(filepath=str(glb))
    meshes = [o for o in bpy.context.scene.objects if o.type == "MESH"]
    for material in bpy.data.materials:
        rebuild(material)
    for o in meshes:
        if len(o.data.uv_layers) < 2:
            raise SystemExit(f"{glb}: mesh {o.name} has no TEXCOORD_1 (kiln's atlas UVs)")
        o.data.uv_layers.active_index = 1
    world = bpy.data.worlds.new("black")
    world.use_nodes = False
    world.color = (0.0, 0.0, 0.0)
    bpy.context.scene.world = world
    return meshes


def principled(material):
    return next(n for n in material.node_tree.nodes if n.type == "BSDF_PRINCIPLED")


def rebuild(material):
    """Replaces the importer's node tree by a Lambertian surface, or a front-only emitter."""
    p = principled(material)
    albedo = tuple(p.inputs["Base Color"].default_value)
    emission = tuple(p.inputs["Emission Color"].default_value)[:3]
    strength = p.inputs["Emission Strength"].default_value
    nodes, links = material.node_tree.nodes, material.node_tree.links
    nodes.clear()
    out = nodes.new("ShaderNodeOutputMaterial")
    diffuse = nodes.new("ShaderNodeBsdfDiffuse")
    # A black surface (the light) gets albedo 1e-4: the bake divides the diffuse light by
    # the albedo and gives 0 where it is 0; 1e-4 reflects a negligible part of it.
    diffuse.inputs["Color"].default_value = (*(max(a, 1e-4) for a in albedo[:3]), 1.0)
    diffuse.inputs["Roughness"].default_value = 0.0
    if strength * max(emission) > 0:
        emit = nodes.new("ShaderNodeEmission")
        emit.inputs["Color"].default_value = (*emission, 1.0)
        emit.inputs["Strength"].default_value = strength
        front = nodes.new("ShaderNodeAddShader")
        links.new(diffuse.outputs[0], front.inputs[0])
        links.new(emit.outputs[0], front.inputs[1])
        facing = nodes.new("ShaderNodeNewGeometry")
        mix = nodes.new("ShaderNodeMixShader")
        links.new(facing.outputs["Backfacing"], mix.inputs["Fac"])
        links.new(front.outputs[0], mix.inputs[1])
        links.new(diffuse.outputs[0], mix.inputs[2])
        links.new(mix.outputs[0], out.inputs["Surface"])
    else:
        links.new(diffuse.outputs[0], out.inputs["Surface"])


def settings(samples, seed, threads):
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = samples
    c.seed = seed
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.sample_clamp_direct = 0.0
    c.sample_clamp_indirect = 0.0
    c.max_bounces = c.diffuse_bounces = 1024
    c.glossy_bounces = c.transmission_bounces = c.volume_bounces = 0
    c.caustics_reflective = c.caustics_refractive = True
    scene.render.threads_mode = "FIXED"
    scene.render.threads = threads


def bake(meshes, width, height, samples, seed, threads, kind="DIFFUSE"):
    """Cycles' irradiance in W/m^2, (height, width, 3) top-down, the mask of baked texels,
    and the bake's wall time in seconds. `kind` "EMIT" bakes emitted radiance instead."""
    settings(samples, seed, threads)
    image = bpy.data.images.new("atlas", width, height, alpha=True, float_buffer=True)
    image.colorspace_settings.name = "Non-Color"
    for material in bpy.data.materials:
        node = material.node_tree.nodes.new("ShaderNodeTexImage")
        node.image = image
        material.node_tree.nodes.active = node
    bpy.ops.object.select_all(action="DESELECT")
    for o in meshes:
        o.select_set(True)
    bpy.context.view_layer.objects.active = meshes[0]
    start = time.perf_counter()
    bpy.ops.object.bake(type=kind, pass_filter={"DIRECT", "INDIRECT"}, margin=0,
                        use_clear=True, target="IMAGE_TEXTURES")
    seconds = time.perf_counter() - start
    pixels = np.array(image.pixels[:], dtype=np.float64).reshape(height, width, 4)[::-1]
    for material in bpy.data.materials:
        nodes = material.node_tree.nodes
        nodes.remove(nodes.active)
    bpy.data.images.remove(image)
    return math.pi * pixels[..., :3], pixels[..., 3] > 0.5, seconds


def main():
    import argparse
    import os

    ap = argparse.ArgumentParser(description="Cycles' irradiance bake of a kiln .glb's atlas")
    ap.add_argument("glb")
    ap.add_argument("out", help=".npz: irradiance (W/m^2, rows top-down), baked mask, "
                    "emitter mask, seconds")
    ap.add_argument("--size", nargs=2, type=int, required=True, metavar=("WIDTH", "HEIGHT"))
    ap.add_argument("--samples", type=int, required=True)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    meshes = load(args.glb)
    irradiance, baked, seconds = bake(meshes, *args.size, args.samples, args.seed, args.threads)
    emitted, _, _ = bake(meshes, *args.size, 1, args.seed, args.threads, kind="EMIT")
    np.savez(args.out, irradiance=irradiance, baked=baked, emitter=emitted.max(axis=-1) > 0,
             seconds=seconds)
    print(f"{args.samples} samples: {seconds:.2f} s", flush=True)
    os._exit(0)  # bpy 4.2 can crash in its own teardown; the result is written


if __name__ == "__main__":
    main()
