//! 2D disk discrete element model. (Filled by the DEM issue.)
