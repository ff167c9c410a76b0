"""docs/figures/blender_partial.png: the tutorial's edit rendered headless in Blender (Workbench):
the shipped hand template with the index finger painted (vertex group from the data's mask, shown
in orange), and the shape key the add-on writes (partial deformation towards h01_fist).

    make blender-addon
    BLENDER_USER_SCRIPTS=$PWD/build/blender-fig BLENDER_USER_CONFIG=$PWD/build/blender-fig/config \\
        blender -b --factory-startup \\
        --python tools/blender-figure.py -- ../shared/data/mh_hand_xl docs/figures/blender_partial.png
"""
import os
import sys

import bpy
import numpy as np
from mathutils import Vector

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
data, out = sys.argv[sys.argv.index("--") + 1:][:2]
data, out = os.path.abspath(data), os.path.abspath(out)

bpy.ops.preferences.addon_install(filepath=os.path.join(ROOT, "build", "pandas_addon.zip"),
                                  overwrite=True)
bpy.ops.preferences.addon_enable(module="pandas_addon")
from pandas_addon import core  # noqa: E402

for o in list(bpy.data.objects):
    bpy.data.objects.remove(o)
ctx, scene = bpy.context, bpy.context.scene
pm = core.pandasmesh()

# the tutorial's steps
bpy.ops.pandas.load_template(name="hand")
X = ctx.active_object
m = pm.Mesh.read(os.path.join(data, "poses", "h01_fist.ply"))
me = bpy.data.meshes.new("h01_fist")
me.from_pydata(m.vertices.tolist(), [], m.faces.tolist())
fist = bpy.data.objects.new("h01_fist", me)
bpy.ops.pandas.group_from_mask(filepath=os.path.join(data, "masks", "index.npy"), group="index")
S = scene.pandas
S.operation, S.group, S.alpha = "PARTIAL", "index", 1.0
S.target.object = fist
bpy.ops.pandas.write_shape_key()

# the figure: the source (key off) beside the edit (key on), the mask in orange
w = np.zeros(len(X.data.vertices))
gi = X.vertex_groups["index"].index
for v in X.data.vertices:
    for g in v.groups:
        if g.group == gi:
            w[v.index] = g.weight
col = X.data.color_attributes.new("mask", "FLOAT_COLOR", "POINT")
grey, orange = np.array([0.72, 0.72, 0.74, 1.0]), np.array([1.0, 0.45, 0.08, 1.0])
C = grey[None, :] * (1 - w[:, None]) + orange[None, :] * w[:, None]
col.data.foreach_set("color", C.astype(np.float32).ravel())
edit = X.copy()
edit.data = X.data.copy()
scene.collection.objects.link(edit)
for kb in X.data.shape_keys.key_blocks:
    kb.value = 0.0
lo, hi = np.min(core.mesh_vertices(X), 0), np.max(core.mesh_vertices(X), 0)
span = hi - lo
edit.location.x = -span[0] * 1.1                  # the fingers point +X: the edit on the left
centre = (lo + hi) / 2 - np.array([span[0] * 0.55, 0, 0])

cam = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
scene.collection.objects.link(cam)
cam.data.type, cam.data.ortho_scale = "ORTHO", span[0] * 2.45
view = np.array([0.0, 1.0, -0.75])                # the palm side (+Y), from below the fingers
view /= np.linalg.norm(view)
cam.location = tuple(centre + view)
cam.rotation_euler = Vector(tuple(-view)).to_track_quat("-Z", "Y").to_euler()
scene.camera = cam
scene.render.engine = "BLENDER_WORKBENCH"
scene.display.shading.light = "STUDIO"
scene.display.shading.color_type = "VERTEX"
scene.display.shading.show_cavity = True
scene.render.resolution_x, scene.render.resolution_y = 960, 420
scene.render.film_transparent = False
scene.world = scene.world or bpy.data.worlds.new("world")
scene.render.filepath = out
scene.render.image_settings.file_format = "PNG"
bpy.ops.render.render(write_still=True)
print("wrote", out)
