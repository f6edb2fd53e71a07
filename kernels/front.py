"""Design A's first passes fused into one kernel: transform, clip, rasterize and plane.

``kernel_clip_raster`` transforms the vertices (a first parallel loop), then runs, per input
triangle, :func:`tcoaster.kernels.clip.kernel_clip`'s
clipping, then for each of its drawn slots design A's per-triangle ``atomic_min`` raster
(:func:`tcoaster.kernels.raster.func_raster_rect`; triangles with big boxes go to the tile
pass's list instead) and the shading planes (:func:`tcoaster.kernels.shade.func_slot_planes`).
Separate kernels did the same work (the tiled design still runs ``kernel_clip`` and
``kernel_planes``), but each launch costs ~0.2 ms here (Taichi's Python argument handling and
the thread pool's round trip), and the later passes looped over every slot (2 per input
triangle) to find the few thousand drawn ones.
"""
import taichi as ti

from .clip import VERTEX_BLOCK, func_clip_triangle, func_transform_block
from .raster import func_big_pass, func_raster_rect, func_split_count, func_split_item, keys_2d
from .shade import func_shade_row_lanes, func_slot_planes, plane_1d, quads_2d, texg_3d
from .texture import func_texture_row
from .types import f32_1d, f32_2d, f32_3d, i32_1d, i32_2d, i64_2d, vf3_1d, vf4_1d, vi3_1d


@ti.kernel
def kernel_clip_raster(clip_pos: vf4_1d, screen_pos: vf4_1d, outcode: i32_1d,
                       indices: vi3_1d, n_vertices: ti.i32, n_triangles: ti.i32, width: ti.i32,
                       height: ti.i32, cull_backfaces: ti.i32, tri_screen: f32_2d,
                       tri_bary: f32_2d, tri_flag: i32_1d, tri_bbox: i32_2d,
                       big_pixels: ti.i32, packed: i64_2d, big_list: i32_1d,
                       big_count: i32_1d, vertices: vf3_1d, normals: vf3_1d, colors: vf3_1d,
                       uvs: vf3_1d, view_proj: f32_2d, params: f32_1d, tri_plane: plane_1d):
    """Transform every vertex (:func:`tcoaster.kernels.clip.kernel_transform`'s work, the
    first of the kernel's two parallel loops), then clip, rasterize (small triangles) and
    plane every triangle (design A, passes 1-3 and the planes;
    :func:`tcoaster.kernels.raster.kernel_raster_big` follows)."""
    for block in range((n_vertices + VERTEX_BLOCK - 1) // VERTEX_BLOCK):
        func_transform_block(block, vertices, view_proj, n_vertices, width, height, clip_pos,
                             screen_pos, outcode)
    for i_t in range(n_triangles):
        func_clip_triangle(i_t, clip_pos, screen_pos, outcode, indices, n_vertices, width, height,
                           cull_backfaces, tri_screen, tri_bary, tri_flag, tri_bbox)
        for half in ti.static(range(2)):
            slot = 2 * i_t + half
            flag = tri_flag[slot]
            if flag != 0:
                w = tri_bbox[slot, 2] - tri_bbox[slot, 0] + 1
                h = tri_bbox[slot, 3] - tri_bbox[slot, 1] + 1
                if w * h > big_pixels:
                    big_list[ti.atomic_add(big_count[0], 1)] = slot
                elif not func_raster_rect(tri_screen, tri_bbox, slot, 0, 0, width - 1,
                                          height - 1, packed, True):
                    tri_flag[slot] = 0  # covered no centre: nothing to shade
                    flag = 0
                if flag != 0:
                    func_slot_planes(slot, flag, vertices, normals, colors, uvs, indices,
                                     tri_screen, tri_bary, tri_flag, tri_bbox, params,
                                     tri_plane)


@ti.kernel
def kernel_big_shade_lanes(tri_screen: f32_2d, tri_bbox: i32_2d, big_list: i32_1d,
                           big_count: i32_1d, tile_size: ti.i32, n_threads: ti.i32,
                           packed: i64_2d, packed_groups: keys_2d, tri_plane: plane_1d,
                           tri_flag: i32_1d, params: f32_1d, image: quads_2d, texels: i32_1d,
                           tex_info: i32_1d, tex_rgb: f32_3d, tex_groups: texg_3d):
    """Design A's last passes on the CPU in one kernel (compiled under
    :func:`tcoaster.runtime.lane_vectors`): the big triangles by tiles
    (:func:`tcoaster.kernels.raster.kernel_raster_big` with ``lanes``), then the shading
    (:func:`tcoaster.kernels.shade.kernel_shade_lanes`), with the texture pass
    (:func:`tcoaster.kernels.texture.kernel_texture`: ``texels`` and ``tex_info`` sampled into
    ``tex_rgb``, read back as ``tex_groups``) between them when ``params`` says the frame is
    textured: parallel loops of one launch (each launch costs ~0.2 ms here)."""
    func_big_pass(tri_screen, tri_bbox, big_list, big_count, tile_size, n_threads, packed,
                  packed_groups, True)
    n_rows = func_split_count(image.shape[0], n_threads)
    for it in range(n_rows):
        y = func_split_item(it, n_rows, n_threads)
        if y < image.shape[0] and params[28] > 0:
            func_texture_row(y, packed, tri_plane, tri_flag, texels, tex_info, tex_rgb)
    for it in range(n_rows):
        y = func_split_item(it, n_rows, n_threads)
        if y < image.shape[0]:
            func_shade_row_lanes(y, packed_groups, tri_plane, tri_flag, params, image,
                                 tex_groups)
