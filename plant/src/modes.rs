//! Chapter-4 mode analysis (being written).
