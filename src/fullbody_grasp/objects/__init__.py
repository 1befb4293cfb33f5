"""Object meshes for the simulator: decimation, mass from volume x density, CoACD hulls.

    prepare_object(src_ply, out_dir, cfg, cache_dir=None) -> info dict
    table_box(table_ply) -> {"extents", "center", "top_z_local", "source_mesh"}

On disk (``results/{p}/objects/``): ``{obj}/visual.ply`` (decimated mesh, GRAB object frame),
``{obj}/hull_NNN.ply`` (convex collision hulls), ``{obj}/info.json`` (mass, volume_m3, com,
inertia about the COM, extents, bounds, hull list, decimation report, CoACD settings),
``table.json`` (table box extents, centre, top_center_local: the
top-face centre in the table mesh frame, i.e. where ``Scene.reset(table_pose=...)`` points), ``manifest.json`` and ``provenance.json``.
"""
from .prepare import convex_decompose, decimate, mass_properties, prepare_object, table_box

__all__ = ["convex_decompose", "decimate", "mass_properties", "prepare_object", "table_box"]
