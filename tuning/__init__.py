"""Searches of the realtime settings against the ground truth; nothing imports it but the CLI (:mod:`claybench`):
one-setting sweeps (:mod:`tuning.sweeps`, appended to the comparison by :mod:`tuning.sweep_report`) and the tune
(:mod:`tuning.space` → :mod:`tuning.objective` → :mod:`tuning.search` on an executor of
:mod:`shared_scene.executors`, written by :mod:`tuning.report`)."""
