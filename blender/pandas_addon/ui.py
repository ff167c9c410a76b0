"""The sidebar panel (3D view > N > PaNDaS): model, operation and its poses and masks, alpha,
options, live preview and the Write Shape Key button."""
import bpy

from . import core


def _pose(layout, pose, label):
    row = layout.row(align=True)
    row.prop(pose, "object", text=label)
    if pose.object is not None and pose.object.data.shape_keys is not None:
        row.prop_search(pose, "shape_key", pose.object.data.shape_keys, "key_blocks", text="")


def _group(layout, holder, obj, text="Mask"):
    if obj is not None and obj.type == "MESH":
        layout.prop_search(holder, "group", obj, "vertex_groups", text=text)


class VIEW3D_PT_pandas(bpy.types.Panel):
    bl_space_type = "VIEW_3D"
    bl_region_type = "UI"
    bl_category = "PaNDaS"
    bl_label = "PaNDaS"

    def draw(self, context):
        s, obj, L = context.scene.pandas, context.active_object, self.layout
        col = L.column(align=True)
        col.prop(s, "model")
        if s.model == "FILE":
            col.prop(s, "model_file", text="")
        row = L.row(align=True)
        for name in core.SHIPPED:
            row.operator("pandas.load_template", text="Add %s template" % name).name = name
        if obj is None or obj.type != "MESH":
            L.label(text="Select a mesh: the active object is the source", icon="INFO")
            return
        L.label(text="Source: " + obj.name, icon="MESH_DATA")
        L.prop(s, "operation")
        box = L.box()
        if s.operation in ("DEFORM", "PARTIAL"):
            _pose(box, s.target, "Target")
        if s.operation in ("PARTIAL", "TRANSFER", "STATS"):
            _group(box, s, obj)
        if s.operation == "MIX":
            for i, layer in enumerate(s.layers):
                r = box.row(align=True)
                _pose(r, layer.pose, "%d" % (i + 1))
                _group(r, layer, obj, text="")
                r.operator("pandas.layer_remove", text="", icon="X").index = i
            box.operator("pandas.layer_add", icon="ADD")
        if s.operation == "TRANSFER":
            box.prop(s, "identity")
            _pose(box, s.target, "Pose of B")
        if s.operation == "STATS":
            box.prop(s, "poses")
            box.prop(s, "stats_mode")
            if s.stats_mode > 0:
                box.prop(s, "stats_c", slider=True)
        if s.operation in ("DEFORM", "PARTIAL", "TRANSFER"):
            L.prop(s, "alpha", slider=True)
        opts = L.column(align=True)
        opts.prop(s, "axes")
        opts.prop(s, "decode")
        if s.operation in ("PARTIAL", "MIX", "TRANSFER", "STATS"):
            opts.prop(s, "frame")
            opts.prop(s, "weights")
            if s.weights == "RULE":
                opts.prop(s, "rule")
            opts.prop(s, "soft")
        row = L.row(align=True)
        row.prop(s, "live", toggle=True, icon="HIDE_OFF")
        row.operator("pandas.encode", text="", icon="FILE_REFRESH")
        L.operator("pandas.write_shape_key", icon="SHAPEKEY_DATA")
        L.operator("pandas.group_from_mask", icon="GROUP_VERTEX")
        if s.error:
            L.label(text=s.error, icon="ERROR")


CLASSES = (VIEW3D_PT_pandas,)
