//! IK placeholder
