//! Bus schema.
