"""PointNet++, dataset, training and inference. torch is imported only by the training and
checkpoint modules; predictor and portable (numpy, numba) plan without it."""
