"""Mitsuba 3 ground truth of the same scene file.

Importing it selects the Dr.Jit backend and sets the matching Mitsuba variant.
"""

from .variant import mitsuba_variant

mitsuba_variant()
