"""Loss modules (TorchRL ``LossModule`` subclasses), one loss per file."""
