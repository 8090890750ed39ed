"""Statics of the platform: geometry of the cables, required wrench, sag-aware structure, tension
distribution and the exact forward-statics (truth) simulator."""
