"""Coverage: fields to sweep, coverage plans for a skid-steer robot, and what a run swept.

Between ``core`` and ``evaluation`` in the layers: shapely and numpy, no ROS, no files
(:mod:`ssmr_control.io.field` reads field files).

- :mod:`.field`: the field as data (boundary, keep-outs, start, lane heading), validated;
- :mod:`.plan`: :func:`~.plan.plan_coverage`, a field and a swath to a way-point mission;
  its steps in :mod:`.settings` (the constants, :class:`~.settings.PlanSettings`),
  :mod:`.region` (the way-point region, contours, lanes), :mod:`.tour` (the order of
  the contours and lanes, the transits) and :mod:`.turns` (the way-points at the turns);
- :mod:`.sweep`: :func:`~.sweep.sweep_metrics`, the coverage, overlap and keep-out path of a run.
"""

__all__ = ["SWEEP_KEYS"]

#: What a sweep reports (``ssmr eval --coverage`` JSON keys, in order); defined here, without
#: shapely, so that the evaluation path imports shapely only when it measures a sweep.
SWEEP_KEYS = ("coverage", "overlap", "missed_area_m2", "keep_out_path_m")
