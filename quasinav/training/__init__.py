"""Training: the loop (:func:`~quasinav.training.loop.run`), atomic checkpoints and the run logger."""
