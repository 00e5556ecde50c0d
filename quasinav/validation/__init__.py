"""Validation harnesses, never imported by the runtime packages: quasimetric grid worlds, the toy CMDP of the
CPO step, the sim-to-sim comparison and the twin calibration trials."""
