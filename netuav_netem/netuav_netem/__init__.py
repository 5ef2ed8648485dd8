"""netuav_netem."""
