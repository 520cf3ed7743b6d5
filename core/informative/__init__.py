"""Informative-frame networks, DCT baseline, training, scoring, the Table II experiment."""
