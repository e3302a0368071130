# Localization evaluation (eval/eval_localization.py). Defaults run on a CPU in a few
# minutes; the issue's size is robots=1000 steps=1200 (2 minutes at 10 Hz).
seed: 0
robots: 8             # simulated runs per method, vmapped
steps: 300            # updates of dt seconds (motion + sensor each)
dt: 0.1               # s
kidnap_step: 150      # update at which each robot is carried away; -1: none
recover_radius: 0.5   # m, error below which a robot counts as localized
recover_hold: 10      # updates the error must stay below recover_radius
methods: ["plpdl:16", "plpdl:32", "plpdl:64", "markov:40", "markov:20", "mcl:100", "mcl:1000", "mcl_srl:1000"]
heading_bins: 16      # Markov grid headings
plot_steps: [5, 100, 160]  # updates at which the densities are drawn
out: out/localization
