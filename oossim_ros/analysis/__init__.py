"""Bag replay analysis: energy, passivity proof, contact events, fidelity, timing, SDR."""
