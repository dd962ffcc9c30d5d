"""Shared by the visual-fit rules (fit-colour11.sh, fit-refine12.sh): the neutral-at-rest bias
check of issue 10 on fit-rest.sh's take. One JSON line: the frames at rest (tracked, the true
lips within 0.045 cm of the neutral face's, from `test_fit --frames`) and the four largest
mean mouth and jaw weights of the FIT there. Not a benchmark (scripts/bench runs bench.d/*.sh
only). Usage: rest_weights.py PF FIT_JSON NAME VARIANT (FIT_JSON: framecat --json --only FIT)."""
import json, sys
lines = open(sys.argv[1]).read().splitlines()
names = lines[0].split()[9:]
rows = [l.split() for l in lines[1:] if l.strip()]
rest = {round(float(r[0]), 4): r for r in rows if int(r[1]) and float(r[7]) < 0.045}
fits = [f for f in map(json.loads, open(sys.argv[2])) if round(f['t_us'] / 1e6, 4) in rest]
mean = lambda a: sum(a) / len(a) if a else None
top = sorted(((mean([f['w_exp'][i] for f in fits]), nm) for i, nm in enumerate(names)
              if nm.startswith(('mouth', 'jaw'))), reverse=True)[:4] if fits else []
print(json.dumps({'name': sys.argv[3], 'variant': sys.argv[4], 'rest_frames': len(fits),
                  'largest_mean_mouth_weights': [[nm, round(v, 3)] for v, nm in top]}))
