# Walk learning on one GPU: every cell of the seed's set-up (8 directions x 2 walk types
# x forward/backward = 32 cells), 15 policies + current, 16 worlds each: 8192 MJX worlds
# per iteration.
seed: 0
iterations: 60
cells:
  num_directions: 8
  backward: [false, true]
  types:
    - name: fast
      drift: 0.5
      roll_pitch: 0.2
      fall: 0.5
    - name: stable
      drift: 1.0
      roll_pitch: 1.0
      fall: 2.0
learner:
  num_policies: 15
  step_size: 2.0
  optimizer: sgd
  epsilon_scale: 1.0
worlds_per_policy: 16
episode_seconds: 3.0
warmup_seconds: 1.0
backend: mjx
physics: fast
checkpoint_every: 10
final_eval_worlds: 100
video_seconds: 4.0       # needs offscreen GL (EGL/OSMesa) and imageio-ffmpeg; else skipped
