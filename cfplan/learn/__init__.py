"""The only package that imports torch: PointNet++, dataset, training, inference."""
