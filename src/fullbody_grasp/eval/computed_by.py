"""What computed each number of a metrics document: the ``computed_by`` entry every metrics.json records.

``computed_by(method)`` gives, for the stage that writes the document and for every metric key, the rule (the
paper's definition as implemented), the function and the config keys it reads. ``fbg trace`` reads it back to
answer "where does this table cell come from" in four lines (``report.trace``). Keep an entry beside the code it
names: a test resolves every function named here.
"""
from __future__ import annotations

# methods scored from policy rollouts in the simulator (the evaluate stage; tpose_hold: its stub policy)
ROLLOUT_METHODS = ("ours", "tpose_hold")


def stage_of(method: str) -> str:
    """The stage (registry name) that writes the metrics of ``method``; any other method is a baseline."""
    return "evaluate" if method in ROLLOUT_METHODS else (
        "evaluate_ground_truth" if method == "ground_truth" else "evaluate_baselines")


_MEAN = "mean over the phase's scored sequences (eval.score.aggregate)"
_GEOM = ["eval.contact_m", "eval.geometry_backend"]
_PER_METRIC = {
    "gd": ("GD: mean over frames of the lowest SMPL-X vertex's distance to the ground (supp. Metric details), mm; "
           + _MEAN, "fullbody_grasp.eval.metrics.ground_distance", ["eval.ground_z_m"]),
    "gd_sim": ("GD measured on the simulated bodies' collision points, mm (ours only); " + _MEAN,
               "fullbody_grasp.eval.rollout.sim_lowest_z", ["eval.ground_z_m"]),
    "fs": ("FS: share of frames whose foot-ground contact point moves more than the threshold (after GOAL), %; "
           + _MEAN, "fullbody_grasp.eval.metrics.foot_skating", ["eval.foot_skate_m_per_frame", "eval.fs_reference_fps"]),
    "iv": ("IV: object voxels inside the closed hand mesh x pitch^3 over the phase's interpenetration frames, cm^3; "
           + _MEAN, "fullbody_grasp.eval.metrics.interpenetration_volume",
           ["eval.voxel_pitch_m", "eval.winding_threshold", "eval.interpenetration_frames", "eval.geometry_backend"]),
    "id": ("ID: deepest hand vertex inside the object over the interpenetration frames, mm; " + _MEAN,
           "fullbody_grasp.eval.metrics.interpenetration_depth",
           ["eval.winding_threshold", "eval.interpenetration_frames", "eval.geometry_backend"]),
    "cr": ("CR: share of hand vertices within contact_m of the object surface, mean over frames; " + _MEAN,
           "fullbody_grasp.eval.score.score_sequence", _GEOM + ["eval.hand_joint_ids"]),
    "ttr": ("TTR: targets reached / targets, pooled over all trajectories (supp.); a rollout that never grasped "
            "fails its targets (eval.score.aggregate)", "fullbody_grasp.eval.metrics.ttr_sequential",
            ["eval.ttr_radius_m", "eval.ttr_seconds", "eval.ttr_mode"]),
}
_SUCCESS = {
    "ours": ("Success: share of rollouts whose object is held (off its support, touching the hand) for "
             "success_hold_seconds in the simulator; a rollout that never touched it fails (eval.score.aggregate)",
             "fullbody_grasp.eval.rollout.sim_success",
             ["eval.success_hold_seconds", "eval.success_support_tol_m", "eval.ground_z_m", "eval.contact_m"]),
    "kinematic": ("Success: share of sequences whose phase frame, held with the PD in the simulator without a table "
                  "for success_hold_seconds, keeps the object (eval.score.aggregate)",
                  "fullbody_grasp.eval.hold.kinematic_success",
                  ["eval.success_hold_seconds", "eval.hold_close_offset_rad", "eval.hold_table_xy_m",
                   "eval.hold_grasp_frame", "eval.success_support_tol_m"]),
}


def computed_by(method: str) -> dict:
    """The ``computed_by`` entry of a metrics document of ``method`` (ours, tpose_hold, ground_truth, a baseline)."""
    rollout = method in ROLLOUT_METHODS
    smooth = ["eval.smoothing_sigma_frames"] if rollout else []    # ours are Gaussian-smoothed before scoring
    metrics = {k: {"rule": r, "function": f, "config": list(c) + smooth} for k, (r, f, c) in _PER_METRIC.items()}
    r, f, c = _SUCCESS["ours" if rollout else "kinematic"]
    metrics["success"] = {"rule": r, "function": f, "config": list(c)}
    if not rollout:
        metrics.pop("gd_sim")
    return {"stage": stage_of(method), "scored_by": "fullbody_grasp.eval.score.score_sequence", "metrics": metrics}
