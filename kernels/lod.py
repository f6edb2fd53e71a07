"""Discrete level-of-detail selection by camera distance (thesis 5.5.7, Fig 5.19).

Levels are numbered 0 (most detailed) .. L-1. A distance ``d`` wants level
``#{thresholds <= d}`` (``thresholds[L - 1]``, ascending). Rails choose a level per segline;
sleepers and supports per instance.
"""
import taichi as ti

from .types import f64_1d, f64_2d, i32_1d, i32_2d



@ti.func
def func_wanted_level(d: ti.f64, thresholds: ti.template()) -> ti.i32:
    level = 0
    for i in range(thresholds.shape[0]):
        if thresholds[i] <= d:
            level = i + 1
    return level


@ti.kernel
def kernel_select_seglines(fine_points: f64_2d, n_fine: ti.i32, ratio: i32_1d,
                           thresholds: f64_1d, cameras: f64_2d, out_level: i32_2d):
    """Level of every segline, walking each segment from its start (thesis Fig 5.19).

    The walk stands on a point ``i`` of the finest grid (``n_fine`` seglines per segment,
    level ``m`` has ``n_fine / ratio[m]``). The distance from the camera to point ``i`` wants
    level ``w``; the walk takes the coarsest level ``m <= w`` that has point ``i``
    (``i % ratio[m] == 0``), draws that level's segline starting there and moves
    ``ratio[m]`` fine steps on. So a switch to a lower level waits for a point that exists in
    it, a switch back to a higher one is always possible, and every stretch of the segment is
    drawn by exactly one level.

    Parameters
    ----------
    fine_points : ndarray[G * (n_fine + 1), 3] float64, the finest level's segline points of
        each drawn segment, segment-major (m).
    n_fine : int, seglines per segment at level 0.
    ratio : ndarray[L] int32, ``n_fine / seglines of level m`` (``ratio[0] == 1``).
    thresholds : ndarray[L - 1] float64, distances (m) where levels 1.. start.
    cameras : ndarray[C, 3] float64, camera positions (m).
    out_level : ndarray[C, G * n_fine] int32 (out): at the fine index where a drawn segline
        starts, its level; ``-1`` at fine indices covered by a coarser segline.
    """
    n_seg = fine_points.shape[0] // (n_fine + 1)
    n_levels = ratio.shape[0]
    for i_c, i_g in ti.ndrange(cameras.shape[0], n_seg):
        cam = ti.Vector([cameras[i_c, 0], cameras[i_c, 1], cameras[i_c, 2]])
        i = 0
        while i < n_fine:
            k = i_g * (n_fine + 1) + i
            p = ti.Vector([fine_points[k, 0], fine_points[k, 1], fine_points[k, 2]])
            m = ti.min(func_wanted_level((p - cam).norm(), thresholds), n_levels - 1)
            while m > 0 and i % ratio[m] != 0:
                m -= 1
            out_level[i_c, i_g * n_fine + i] = m
            for j in range(1, ratio[m]):
                out_level[i_c, i_g * n_fine + i + j] = -1
            i += ratio[m]


@ti.kernel
def kernel_wanted_levels(points: f64_2d, thresholds: f64_1d, cameras: f64_2d,
                         out_level: i32_2d):
    """Level wanted at each point by its camera distance (sleepers, supports).

    Parameters
    ----------
    points : ndarray[N, 3] float64 (m); thresholds : ndarray[L - 1] float64 (m);
    cameras : ndarray[C, 3] float64 (m); out_level : ndarray[C, N] int32 (out).
    """
    for i_c, i_p in ti.ndrange(cameras.shape[0], points.shape[0]):
        d = ti.sqrt((points[i_p, 0] - cameras[i_c, 0]) ** 2
                    + (points[i_p, 1] - cameras[i_c, 1]) ** 2
                    + (points[i_p, 2] - cameras[i_c, 2]) ** 2)
        out_level[i_c, i_p] = func_wanted_level(d, thresholds)
