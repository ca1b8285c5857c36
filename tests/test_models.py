"""Tests of the models layer (uamcts.models): the saved-file format stays readable."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uamcts.models.gp import GPModel

# A GP file written by the code before the models layer was split into modules (5 rows,
# n_restarts_optimizer=1). It must keep loading, predicting and re-saving bit for bit.
# The backslashes only wrap long lines here; the text has none.
GP_FILE_V1 = """\
{
 "content": {
  "fit_warnings": [
   "ConvergenceWarning: The optimal value found for dimension 0 of parameter\
 k1__k1__sigma_0 is close to the specified lower bound 1e-05. Decreasing the bound and\
 calling fit again may find a better value.",
   "ConvergenceWarning: The optimal value found for dimension 0 of parameter\
 k2__noise_level is close to the specified lower bound 2.9111234025210326e-05. Decreasing\
 the bound and calling fit again may find a better value."
  ],
  "hyperparameters": {
   "length_scale": 8.220340798381663,
   "rq_alpha": 38119.07722612561,
   "sigma_0": 9.999999999999997e-06,
   "white_noise": 2.9111234025210302e-05
  },
  "scaling": {
   "x_mean": [
    23.0,
    1.8,
    0.76
   ],
   "x_scale": [
    17.776388834631177,
    0.291547594742265,
    0.3261901286060018
   ],
   "y_mean": 32.45,
   "y_scale": 18.53402276895116
  },
  "settings": {
   "include_noise": false,
   "kernel": "dotproduct+rq",
   "n_restarts_optimizer": 1,
   "noise": "white",
   "noise_bounds": [
    0.01,
    10000.0
   ],
   "noise_level": 1.0,
   "normalize_y": true,
   "random_state": 0,
   "scale_features": true
  },
  "training": {
   "X": [
    [
     0.0,
     1.5,
     0.5
    ],
    [
     10.0,
     1.75,
     1.0
    ],
    [
     20.0,
     2.0,
     0.3
    ],
    [
     35.0,
     2.25,
     0.8
    ],
    [
     50.0,
     1.5,
     1.2
    ]
   ],
   "y": [
    6.5,
    22.25,
    27.0,
    48.5,
    58.0
   ]
  }
 },
 "format": "uamcts.models.gp.GPModel",
 "format_version": 1,
 "sha256": "018df7703536ca754d1cedf0f83adc5c66c17fca752d9e2a78041d8ec5941fad"
}
"""
# the "sha256" field of the file (a hash of its content, not of the file)
GP_FILE_V1_SHA256 = "018df7703536ca754d1cedf0f83adc5c66c17fca752d9e2a78041d8ec5941fad"
# predict_mean_var_prior of the rows below by the code that wrote the file, as float.hex
GP_FILE_V1_ROWS = [[5.0, 1.75, 0.5], [40.0, 2.0, 1.0], [80.0, 2.25, 1.5]]
GP_FILE_V1_PREDICTION = (
    ["0x1.a36036f433ddep+3", "0x1.a2cf94066b04cp+5", "0x1.85adebc3910c2p+6"],
    ["0x1.2d450d5d5a000p-4", "0x1.31a96ccc1c000p-3", "0x1.ca379f7814400p+2"],
    ["0x1.ce084a425e971p+9", "0x1.f6a40917fc246p+9", "0x1.93da2668137a1p+12"],
)


def test_old_gp_file_loads_predicts_and_resaves_byte_identically(tmp_path: Path) -> None:
    old = tmp_path / "old.json"
    old.write_bytes(GP_FILE_V1.encode("ascii"))
    model = GPModel.load(old)
    assert model.to_dict()["sha256"] == GP_FILE_V1_SHA256
    predicted = model.predict_mean_var_prior(np.array(GP_FILE_V1_ROWS))
    for values, expected in zip(predicted, GP_FILE_V1_PREDICTION, strict=True):
        assert [float(v).hex() for v in values] == expected
    again = model.save(tmp_path / "again.json")
    assert again.read_bytes() == old.read_bytes()
