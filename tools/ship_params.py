"""Copy one run's result out of a finished run folder's best.json into a params file.

    python tools/ship_params.py sweeps/coman-cpu2 0 robots/coman/params/natural.json

The params file keeps everything best.json says of that run (parameters, nominal metrics,
re-evaluations, selection, seed, generations, the commands and devices that made it) and
names the run folder it came from.
"""

import json
import pathlib
import sys


def main(argv):
  if len(argv) != 4:
    print(__doc__.splitlines()[2].strip())
    return 2
  run_dir, index, out = pathlib.Path(argv[1]), int(argv[2]), pathlib.Path(argv[3])
  best = json.loads((run_dir / "best.json").read_text())
  runs = best["runs"] if "runs" in best else [best]
  entry = dict(runs[index])
  entry["source"] = f"{run_dir}/best.json, run {index}"
  out.write_text(json.dumps(entry, indent=1) + "\n")
  print(f"wrote {out}: {entry['metrics']}")
  return 0


if __name__ == "__main__":
  sys.exit(main(sys.argv))
