# Batched 4v4 strategy evaluation (eval/eval_strategies.py). Defaults run on a CPU in a
# few minutes: full two-half matches of 600 s at a 10 Hz decision tick.
match:
  dt: 0.1                 # s, control = decision = communication tick (10 Hz)
  half_duration: 600.0    # s, two halves
  ball_forget: 10.0       # s, a ball seen 10 s ago is no longer used (seed 7.4)
  robot:
    forward_speed: 0.30   # m/s, defaults until a walk table exists
    backward_speed: 0.20
    side_speed: 0.20
    turn_rate: 2.0        # rad/s
    walk_table: null      # path to walk_table.json (aibojax.io.walk_table) to use its speeds
    noise_rel: 0.1
    noise_abs: 0.02
  ball:
    decel: 0.6            # m/s^2
    restitution: 0.6
    substeps: 4
  perception:
    fov_deg: 56.9
    ball_range: 3.5
    detect_prob: 0.9
  localization:
    position_sigma: 0.08
    angle_sigma: 0.06
  comm:
    loss_prob: 0.1
    bit_error_rate: 1.0e-5
    num_slots: 32
    latency: 0
    send_period: 3
    timer_threshold: 10
eval:
  strategies: [fuzzy_tsd, all_attack, all_defence, random]
  matches_per_pairing: 16
  batch_size: 48
  heatmap_every: 10       # ticks between ball samples for the heatmap
  replay_seconds: 60.0
  replay_format: gif
  seed: 0
  out: out/match
