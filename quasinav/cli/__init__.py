"""Command-line entry points (thin Hydra/argparse wrappers around run functions)."""
