"""Searches of the realtime settings against the ground truth; nothing else imports it. Today: one-setting sweeps
of the splatter (:mod:`tuning.sweeps`)."""
