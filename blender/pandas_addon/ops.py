"""The add-on's operators: write the edit as a shape key, encode the poses, load a shipped
template, paint a vertex group from a mask file, mix layers, clear the caches.  Every failure is a
report with the library's (or the add-on's) one-line message, never a traceback."""
import bpy
import numpy as np
from bpy.props import IntProperty, StringProperty

from . import core
from .props import addon_prefs


def _fail(op, e):
    msg = str(e) if isinstance(e, (core.AddonError, RuntimeError, ValueError, OSError)) \
        else "%s: %s" % (type(e).__name__, e)
    op.report({"ERROR"}, "PaNDaS: " + msg)
    return {"CANCELLED"}


class PANDAS_OT_write_shape_key(bpy.types.Operator):
    """Decode the edit and keep it as a new shape key of the active object (undoable)"""
    bl_idname = "pandas.write_shape_key"
    bl_label = "Write Shape Key"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        s, obj = context.scene.pandas, context.active_object
        try:
            V, name = core.compute(s, obj, addon_prefs(context))
        except Exception as e:
            s.error = str(e)
            return _fail(self, e)
        s.error = ""
        if s.live:
            s.live = False          # removes the preview key
        kb = core.write_key(obj, name, V)
        obj.active_shape_key_index = list(obj.data.shape_keys.key_blocks).index(kb)
        self.report({"INFO"}, "PaNDaS: wrote shape key '%s'" % kb.name)
        return {"FINISHED"}


class PANDAS_OT_encode(bpy.types.Operator):
    """Encode the source and the operation's poses now (they are cached per object)"""
    bl_idname = "pandas.encode"
    bl_label = "Encode"

    def execute(self, context):
        s = context.scene.pandas
        try:
            core.compute(s, context.active_object, addon_prefs(context))
        except Exception as e:
            s.error = str(e)
            return _fail(self, e)
        s.error = ""
        self.report({"INFO"}, "PaNDaS: %d codes cached" % len(core.CACHE.codes))
        return {"FINISHED"}


class PANDAS_OT_clear_cache(bpy.types.Operator):
    """Forget the loaded models, encoded sources and codes (after editing a mesh in place)"""
    bl_idname = "pandas.clear_cache"
    bl_label = "Clear Cache"

    def execute(self, context):
        core.CACHE.clear()
        return {"FINISHED"}


class PANDAS_OT_load_template(bpy.types.Operator):
    """Add the shipped model's template mesh (its neutral registered mesh) as a new object"""
    bl_idname = "pandas.load_template"
    bl_label = "Add Template"
    bl_options = {"REGISTER", "UNDO"}
    name: StringProperty(name="Model", default="hand")

    def execute(self, context):
        try:
            pm = core.pandasmesh(addon_prefs(context))
            mesh = pm.Mesh.read(core.template_path(self.name, addon_prefs(context)))
        except Exception as e:
            return _fail(self, e)
        V = core.to_blender(mesh.vertices, context.scene.pandas.axes)
        me = bpy.data.meshes.new(self.name + "_template")
        me.from_pydata(V.tolist(), [], mesh.faces.tolist())
        me.update()
        obj = bpy.data.objects.new(self.name + "_template", me)
        context.collection.objects.link(obj)
        for o in context.selected_objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        context.scene.pandas.model = self.name
        return {"FINISHED"}


class PANDAS_OT_group_from_mask(bpy.types.Operator):
    """Paint a vertex group of the active object from a mask file (the library's formats:
    face indices, per-face weights, painted PLY...): a vertex gets the largest weight of its faces"""
    bl_idname = "pandas.group_from_mask"
    bl_label = "Vertex Group from Mask File"
    bl_options = {"REGISTER", "UNDO"}
    filepath: StringProperty(subtype="FILE_PATH")
    group: StringProperty(name="Group", default="")

    def invoke(self, context, event):
        context.window_manager.fileselect_add(self)
        return {"RUNNING_MODAL"}

    def execute(self, context):
        obj, s = context.active_object, context.scene.pandas
        try:
            if obj is None or obj.type != "MESH":
                raise core.AddonError("the active object must be a mesh")
            pm = core.pandasmesh(addon_prefs(context))
            F = core.mesh_faces(obj.data)
            mesh = pm.Mesh(core.mesh_vertices(obj), F)
            m = mesh.mask_read(bpy.path.abspath(self.filepath))
        except Exception as e:
            return _fail(self, e)
        w = np.zeros(len(obj.data.vertices))
        for j in range(3):
            np.maximum.at(w, F[:, j], m)
        name = self.group or bpy.path.display_name_from_filepath(self.filepath)
        vg = obj.vertex_groups.get(name) or obj.vertex_groups.new(name=name)
        vg.remove(list(range(len(w))))
        for value in np.unique(w[w > 0]):
            vg.add(np.flatnonzero(w == value).tolist(), float(value), "REPLACE")
        s.group = vg.name
        return {"FINISHED"}


class PANDAS_OT_layer_add(bpy.types.Operator):
    """Add a (pose, vertex group) layer to the mix"""
    bl_idname = "pandas.layer_add"
    bl_label = "Add Layer"
    bl_options = {"REGISTER", "UNDO"}

    def execute(self, context):
        context.scene.pandas.layers.add()
        return {"FINISHED"}


class PANDAS_OT_layer_remove(bpy.types.Operator):
    """Remove this layer from the mix"""
    bl_idname = "pandas.layer_remove"
    bl_label = "Remove Layer"
    bl_options = {"REGISTER", "UNDO"}
    index: IntProperty()

    def execute(self, context):
        layers = context.scene.pandas.layers
        if 0 <= self.index < len(layers):
            layers.remove(self.index)
        return {"FINISHED"}


CLASSES = (PANDAS_OT_write_shape_key, PANDAS_OT_encode, PANDAS_OT_clear_cache,
           PANDAS_OT_load_template, PANDAS_OT_group_from_mask, PANDAS_OT_layer_add,
           PANDAS_OT_layer_remove)
