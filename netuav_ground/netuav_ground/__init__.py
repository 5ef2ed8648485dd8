"""netuav_ground."""
