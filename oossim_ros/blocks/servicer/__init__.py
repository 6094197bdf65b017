"""The servicer side of a capture: LWR4+-class arm, two free-floating bodies, capture logic."""
