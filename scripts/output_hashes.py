"""Hash every output of the main commands, to show a refactoring changed no output (or which, and where).

Runs ``demo``, ``frame``, ``gt``, ``score``, ``sequence --reference`` and ``tune`` of small built-in scenes into a
fresh folder (its own ``CLAYBENCH_CACHE``, so the ground truth is rendered, not read), then hashes every file there.
What a run measures (milliseconds, seconds, hosts, dates) differs between any two runs, so JSON is hashed with those
keys dropped, and HTML with every number dropped (its numbers are the JSON's); every other file (EXR, PNG, MP4, PLY,
NPY) is hashed byte for byte. Prints a table, writes ``hashes.json``; with ``--against OLD.json`` lists the files
whose hash differs.

    python scripts/output_hashes.py --out /tmp/hashes_before
    python scripts/output_hashes.py --out /tmp/hashes_after --against /tmp/hashes_before/hashes.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

COMMANDS = {  # name: claybench arguments (the output folder is appended)
    "demo": ["demo"],
    "frame": ["frame", "default", "--runs", "2", "--scale", "0.125"],
    "gt": ["gt", "tiny", "--spp", "4", "--seeds", "2", "--mesh-factor", "0.5", "--scale", "0.125"],
    "score": ["score", "tiny", "--runs", "2", "--spp", "4", "--seeds", "2", "--mesh-factor", "0.5", "--scale", "0.125"],
    "sequence": ["sequence", "seq_disocclusion", "--frames", "4", "--runs", "2", "--modes", "clamp,geometric",
                 "--reference", "--spp", "4", "--seeds", "2", "--mesh-factor", "0.5", "--scale", "0.125"],
    "tune": ["tune", "tiny", "--budget-ms", "1000", "--trials", "4", "--sampler", "grid", "--frames", "3",
             "--warmup", "1", "--spp", "4", "--scale", "0.125", "--mesh-factor", "0.5", "--space", "{space}"],
}  # fmt: skip
SPACE = {"parameters": {"taa": {"kind": "choice", "choices": ["clamp", "geometric"]},
                        "ao_rays": {"kind": "choice", "choices": [1, 4]}}}  # fmt: skip
MEASURED = re.compile(r"(^|_)(ms|s|seconds|time_s|timing|timing_ms|host|hosts|date|elapsed|wall|duration)$|_ms$")
NUMBER = re.compile(r"-?\d+(\.\d+)?([eE][-+]?\d+)?")


def _strip(value):
    """A JSON value without the keys a run measures (:data:`MEASURED`)."""
    if isinstance(value, dict):
        return {k: _strip(v) for k, v in value.items() if not MEASURED.search(str(k))}
    if isinstance(value, list):
        return [_strip(v) for v in value]
    return value


def file_hash(path: Path) -> str:
    """SHA-256 of a file: JSON without its measured keys, HTML without its numbers, anything else as stored."""
    data = path.read_bytes()
    if path.suffix == ".json":
        data = json.dumps(_strip(json.loads(data)), sort_keys=True).encode()
    elif path.suffix == ".html":
        data = NUMBER.sub("#", data.decode()).encode()
    return hashlib.sha256(data).hexdigest()[:16]


def run_all(out: Path, claybench: str) -> None:
    """Every command of :data:`COMMANDS` into ``out``, the tune over the small grid :data:`SPACE`."""
    env = {**os.environ, "CLAYBENCH_CACHE": str(out / "cache")}
    space = out / "inputs" / "space.json"
    space.parent.mkdir(parents=True)
    space.write_text(json.dumps(SPACE))
    for name, args in COMMANDS.items():
        print(f"running {name} ...", flush=True)
        args = [a.replace("{space}", str(space)) for a in args]
        subprocess.run([claybench, *args, "--out", str(out / name)], check=True, env=env, stdout=subprocess.DEVNULL)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--against", type=Path)
    parser.add_argument("--claybench", default=str(Path(sys.executable).with_name("claybench")))
    args = parser.parse_args()
    if args.out.exists():
        shutil.rmtree(args.out)
    run_all(args.out, args.claybench)
    hashes = {str(p.relative_to(args.out)): file_hash(p) for p in sorted(args.out.rglob("*")) if p.is_file()}
    hashes = {k: v for k, v in hashes.items() if not k.endswith((".db", ".lock"))}
    (args.out / "hashes.json").write_text(json.dumps(hashes, indent=1) + "\n")
    print(f"{'file':<80} hash")
    for name, h in hashes.items():
        print(f"{name:<80} {h}")
    if args.against is None:
        return 0
    old = json.loads(args.against.read_text())
    differ = sorted(k for k in old.keys() | hashes.keys() if old.get(k) != hashes.get(k))
    print(f"\n{len(differ)} of {len(hashes)} files differ from {args.against}:")
    for k in differ:
        print(f"  {k}: {old.get(k, 'absent')} -> {hashes.get(k, 'absent')}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
