"""claybench: the command line that wires shared_scene, realtime, offline and comparisons together."""
