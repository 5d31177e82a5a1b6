//! twin core
