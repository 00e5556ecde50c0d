"""Command-line entry points (thin Hydra/argparse wrappers around run functions); :mod:`.preflight` checks a
Hydra CLI's config before any directory is made, :mod:`.arguments` sets up the argparse ones' help."""
