"""netuav_bag."""
