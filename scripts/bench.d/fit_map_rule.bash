# Sourced by the colour output map decisions (fit-map16.sh, fit-map17.sh; not a benchmark
# itself: scripts/bench runs bench.d/*.sh only). The caller sets NAME (the lines' prefix),
# DECIDING (the deciding takes), W (work directory) and the array ml_cand (the candidate's
# mlfit options), then calls fit_map_rule; base and candidate both run facemark --refine-lips.
# The rule (each caller's header states it before its takes existed): adopt only if, on the
# deciding takes, the pooled clear-frame visual mouth Avd is lower; the pooled all-frames fused
# Avd (lipregress --tuned --no-depth) no higher; no take's clear visual Avd more than 0.01 cm
# higher; the pooled clear Cor not lower by more than 0.02; the neutral-at-rest take's every
# mouth weight mean <= 0.05; c^v untouched (pooled clear c^v and the measured-hidden AUC
# within 0.005).
fit_map_rule() {
    . scripts/bench.d/needs.bash
    needs_models "$NAME" || return 0
    needs_avdb "$NAME" || return 0
    needs_test_fit
    mkdir -p "$W"
    local takes
    read -r -a takes <<<"${TAKES:-$DECIDING}"
    fm_base=(--refine-lips)
    fm_cand=(--refine-lips)
    . scripts/bench.d/takes.bash
    heldout_takes_ready "$NAME" "${takes[@]}" || return 0
    . scripts/bench.d/colour_front.bash
    colour_front_takes "$NAME" "$W" 1 "${takes[@]}"
    colour_front_rest "$NAME" "$W"
    python3 - "$NAME" "$W" "$DECIDING" "${takes[@]}" <<'PY'
import json, sys
name, W, deciding, takes = sys.argv[1], sys.argv[2], sys.argv[3].split(), sys.argv[4:]
sys.path.insert(0, 'scripts/bench.d')
from colour_front_pool import take, pooled
js = lambda t, v: take(W, t, v)
P = {v: pooled(W, takes, v, measured=True) for v in ('base', 'cand')}
for v in ('base', 'cand'):
    print(json.dumps({'name': name + '-pooled', 'variant': v, 'takes': takes,
                      **{k: round(x, 4) for k, x in P[v].items()}}))
if sorted(takes) == sorted(deciding):
    rest = json.load(open('%s/rest-cand.json' % W))
    b, c = P['base'], P['cand']
    clear = {t: js(t, 'cand')['avd_clear_cm'] - js(t, 'base')['avd_clear_cm'] for t in takes}
    c1 = c['fit_clear_avd_cm'] < b['fit_clear_avd_cm']
    c2 = c['fused_all_avd_cm'] <= b['fused_all_avd_cm']
    c3 = max(clear.values()) <= 0.01
    c4 = c['fit_clear_cor'] >= b['fit_clear_cor'] - 0.02
    c5 = rest['rest_frames'] > 0 and all(x <= 0.05 for _, x in rest['largest_mean_mouth_weights'])
    c6 = (abs(c['c_visual_clear'] - b['c_visual_clear']) <= 0.005 and
          abs(c['auc_mouth_hidden_min'] - b['auc_mouth_hidden_min']) <= 0.005)
    print(json.dumps({'name': name + '-decision',
                      'pooled_clear_lower': c1,
                      'clear_change_per_take_cm': {t: round(d, 4) for t, d in clear.items()},
                      'pooled_fused_not_higher': c2, 'no_take_clear_worse': c3,
                      'cor_kept': c4, 'rest_target': c5, 'c_visual_untouched': c6,
                      'adopt': c1 and c2 and c3 and c4 and c5 and c6}))
PY
}
