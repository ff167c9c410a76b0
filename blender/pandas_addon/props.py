"""The add-on's settings: the scene's PaNDaS settings (model, operation, poses, masks, alpha) and
the add-on preferences (library, models folder, operator cache, threads)."""
import bpy
from bpy.props import (BoolProperty, CollectionProperty, EnumProperty, FloatProperty,
                       IntProperty, PointerProperty, StringProperty)

from . import core


def _is_mesh(self, obj):
    return obj.type == "MESH"


def refresh(self, context):
    """Property update: when the live preview is on, decode again into the preview shape key."""
    s = context.scene.pandas
    if s.live:
        update_preview(context)


def update_preview(context):
    s, obj = context.scene.pandas, context.active_object
    try:
        V, _ = core.compute(s, obj, addon_prefs(context))
        core.set_preview(obj, V)
        s.error = ""
    except Exception as e:        # shown in the panel: an update callback cannot report
        s.error = str(e)


def _live(self, context):
    if self.live:
        update_preview(context)
    else:
        core.remove_preview(context.active_object)


def addon_prefs(context):
    a = context.preferences.addons.get(__package__)
    return a.preferences if a is not None else None


def _threads(self, context):
    if core._pm is not None and self.threads > 0:
        core._pm.set_threads(self.threads)


class PandasPose(bpy.types.PropertyGroup):
    object: PointerProperty(name="Object", type=bpy.types.Object, poll=_is_mesh, update=refresh,
                            description="A mesh whose vertices are the pose (any connectivity)")
    shape_key: StringProperty(name="Shape key", update=refresh,
                              description="Use this shape key of the object as the pose "
                                          "(empty: the object's basis mesh)")


class PandasLayer(bpy.types.PropertyGroup):
    pose: PointerProperty(type=PandasPose)
    group: StringProperty(name="Vertex group", update=refresh,
                          description="The source's vertex group masking this pose "
                                      "(empty: every face)")


class PandasSettings(bpy.types.PropertyGroup):
    model: EnumProperty(name="Model", update=refresh, items=[
        ("hand", "Hand", "The shipped hand model (the wrist frame of mh_hand)"),
        ("body", "Body", "The shipped body model (Y up, metres)"),
        ("FILE", "File", "A trained .safetensors model")])
    model_file: StringProperty(name="Model file", subtype="FILE_PATH", update=refresh)
    axes: EnumProperty(name="Axes", update=refresh, items=[
        ("LOCAL", "Mesh coordinates",
         "The mesh's local coordinates are the model's frame (PLY import, OBJ import with "
         "Blender's default axes: the Y-up to Z-up turn is in the object's rotation)"),
        ("Z_UP", "Z up",
         "The mesh's local coordinates are Blender Z-up, -Y forward (e.g. after Apply Rotation "
         "on an imported body): converted to the model's Y up, and back")])
    operation: EnumProperty(name="Operation", update=refresh, items=[
        ("PARTIAL", "Partial", "The target pose on the vertex group only"),
        ("DEFORM", "Deform", "The target pose everywhere"),
        ("MIX", "Mix", "Several poses, each on its vertex group"),
        ("TRANSFER", "Transfer", "A pose of another identity, on the vertex group"),
        ("STATS", "Statistics", "Mean and principal modes of a collection of poses")])
    target: PointerProperty(type=PandasPose)
    group: StringProperty(name="Mask", update=refresh,
                          description="Vertex group of the source: its weights are a soft mask "
                                      "(empty: every face)")
    layers: CollectionProperty(type=PandasLayer)
    identity: PointerProperty(name="Identity B", type=bpy.types.Object, poll=_is_mesh,
                              update=refresh,
                              description="Transfer: the neutral mesh of the identity the pose is of")
    poses: PointerProperty(name="Poses", type=bpy.types.Collection, update=refresh,
                           description="Statistics: the collection of pose meshes")
    stats_mode: IntProperty(name="Mode", min=0, max=64, default=0, update=refresh,
                            description="0: the mean code; k: the mean + c sigma_k u_k")
    stats_c: FloatProperty(name="c (sigmas)", default=0.0, soft_min=-3.0, soft_max=3.0,
                           update=refresh)
    alpha: FloatProperty(name="Alpha", default=1.0, soft_min=0.0, soft_max=1.0, update=refresh,
                         description="How far towards the pose (0: the source)")
    frame: EnumProperty(name="Frame", update=refresh, items=[
        ("PARENT", "Parent", "Masked parts turn with their surroundings (default)"),
        ("WORLD", "World", "The paper's per-face Jacobians as decoded")])
    decode: EnumProperty(name="Decode", update=refresh, items=[
        ("RESIDUAL", "Residual", "X + D(f, Z) - D(f, 0): exactly the source at alpha 0"),
        ("PLAIN", "Plain", "D(f, Z), the paper's reconstruction")])
    weights: EnumProperty(name="Weights", update=refresh, items=[
        ("SOFT", "Soft", "A face's mask weight is the mean of its three vertices' weights"),
        ("RULE", "Rule", "The library's vertex -> face rule (pandas --vertex-mask --rule): a "
                         "vertex of weight >= 0.5 is in, a face is in or out by the rule")],
        description="How the vertex group's weights become the face mask")
    rule: EnumProperty(name="Rule", update=refresh, items=[
        ("MAJORITY", "Majority", "A face takes part when 2 of its 3 vertices do"),
        ("ANY", "Any", "... when any of its vertices does"),
        ("ALL", "All", "... when all three do")],
        description="Vertex group -> face mask, the library's rule (pandas --rule)")
    soft: FloatProperty(name="Soften", default=0.0, min=0.0, update=refresh,
                        description="Soften the mask across its border over this width "
                                    "(mesh units; 0: as painted)")
    live: BoolProperty(name="Live preview", default=False, update=_live,
                       description="Decode into the shape key 'PaNDaS preview' whenever a "
                                   "setting changes")
    error: StringProperty(name="Last error")


class PandasPreferences(bpy.types.AddonPreferences):
    bl_idname = __package__
    library_path: StringProperty(
        name="Library", subtype="FILE_PATH",
        description="libpandas.so.0 to load, e.g. PREFIX/lib/libpandas.so.0 after make install "
                    "(empty: the bundled one, else the system's); a change needs a restart")
    models_dir: StringProperty(name="Models folder", subtype="DIR_PATH",
                               description="Searched first for hand.safetensors, body.safetensors")
    cache_dir: StringProperty(name="Operator cache", subtype="DIR_PATH",
                              description="Empty: $PANDAS_CACHE, else ~/.cache/pandas/ops")
    threads: IntProperty(name="Threads", default=0, min=0, max=256, update=_threads,
                         description="OpenMP/OpenBLAS threads of Blender's process for PaNDaS "
                                     "(pandas_set_threads; 0: leave as they are)")

    def draw(self, context):
        col = self.layout.column()
        for p in ("library_path", "models_dir", "cache_dir", "threads"):
            col.prop(self, p)
        try:
            col.label(text="Library: PaNDaS %s" % core.pandasmesh(self).version())
        except Exception as e:
            col.label(text=str(e), icon="ERROR")


CLASSES = (PandasPose, PandasLayer, PandasSettings, PandasPreferences)
