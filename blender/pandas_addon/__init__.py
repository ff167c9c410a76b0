"""PaNDaS for Blender: localized pose edits of registered meshes with a trained PaNDaS model
(partial deformation by a painted vertex group, mix, transfer, statistics), over libpandas through
pandasmesh.  Tutorial: docs/blender.md of the PaNDaS repository."""

bl_info = {
    "name": "PaNDaS localized pose edits",
    "author": "PaNDaS in C",
    "version": (0, 1, 0),
    "blender": (3, 4, 0),
    "location": "3D View > Sidebar > PaNDaS",
    "description": "Partial, mixed and transferred pose edits with a learned PaNDaS model, "
                   "vertex groups as masks, results as shape keys",
    "category": "Mesh",
}

import bpy  # noqa: E402

from . import core, ops, props, ui  # noqa: E402

_CLASSES = props.CLASSES + ops.CLASSES + ui.CLASSES


def register():
    for c in _CLASSES:
        bpy.utils.register_class(c)
    bpy.types.Scene.pandas = bpy.props.PointerProperty(type=props.PandasSettings)


def unregister():
    del bpy.types.Scene.pandas
    for c in reversed(_CLASSES):
        bpy.utils.unregister_class(c)
    core.CACHE.clear()
