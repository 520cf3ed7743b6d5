"""Segment classification (the segmentation paper): enhancement (enhance.py), Eq. 1-2 peaks (peaks.py),
segment growth (segmenter.py), outlines (outline.py), description (features.py), the RBF SVM
(classifier.py, evaluate.py), the pipeline on a session (pipeline.py), label propagation, the live
classifier for the view (live.py) and the semantic map."""
