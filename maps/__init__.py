"""Maps: the map model, file formats, occupancy grid and ray casting."""
