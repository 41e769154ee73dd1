"""The system structure of the Gen2 UUV (SystemStructure.ssd), shipped as package data."""
