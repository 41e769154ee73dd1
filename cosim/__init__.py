"""uuv-cosim: the co-simulation layer (build, SSP system, master algorithm, scenarios)."""
