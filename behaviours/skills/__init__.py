"""Skills: localization, planning, control, vision, the arm, the block memory and mapping. Plain
Python over the HAL interfaces and the world model; nothing here imports py_trees or a leaf."""
