"""What a trained controller does: evaluation per body, run directories, figures and video (docs/evaluation.md, docs/figures.md, docs/video.md).

``runs`` reads run directories and params files, ``evaluation`` runs solutions per body with
repeats and noise, ``statistics`` holds the training-vs-test effect sizes, ``figures`` draws the
paper's Figures 6-8 and ``video`` renders a gait headless.
"""
