"""Segment classification (the segmentation paper): enhancement, peak segmentation, description, SVM, semantic map."""
