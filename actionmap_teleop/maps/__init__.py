"""Learning action maps f(x, a) -> ẋ (METHOD.md §3–4) and storing them as TorchScript files.

models.py      encoder and the AE / SCL / SCN decoders, `build_map(kind, cfg)`
losses.py      reconstruction loss and the odd ("(Loss)") regulariser
lipschitz.py   projections after each optimiser step, the bound L, gradient-ascent estimates
training.py    `train_map`: the training loop
model_file.py  `export_map` / `load_map` / `ActionMap`: one validated TorchScript file per map
demos.py       synthetic planar-hand demonstrations (bundled maps, tests)
"""
