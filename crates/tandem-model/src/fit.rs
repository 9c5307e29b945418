//! Geometric compatibility of objects and holes (the Table 3 test). Being written.
