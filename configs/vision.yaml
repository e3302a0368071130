# Vision jobs: train/vision.py (calibrate, export tables), eval/eval_vision.py (score them).
# Defaults run on CPU in minutes; both take key=value overrides of these keys.
seed: 0
pages: 12             # uniformly coloured calibration pages
train_frames: 64      # rendered frames for colour learning
eval_frames: 256      # held-out frames scored against truth
batch: 32
train_pixels: 200000  # labelled pixels sampled for the class centres
margin: 0.05          # LUT: unknown where best - second similarity < margin
noise_sigma: 2.0      # sensor noise, 8-bit units
alpha: [-1.2e-5, -6.0e-6, -8.0e-6]  # true distortion of the rendered camera (Y, Cb, Cr)
beta: [1.0e-3, 9.0e-4, 1.2e-3]
gain_min: 0.75        # lighting gain range
gain_max: 1.25
blob_min_area: 4
blob_min_density: 0.2
max_label_iters: 256
