"""Mitsuba 3 ground truth of the same scene file."""
