//! Range checks of construction parameters: each error names the field (a dotted path) and the
//! rejected value.

use nalgebra::Vector3;

use crate::error::PlantError;

pub(crate) fn check_pos(field: &str, v: f64) -> Result<(), PlantError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(PlantError::param(field, v, "finite and > 0"))
    }
}

pub(crate) fn check_nonneg(field: &str, v: f64) -> Result<(), PlantError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(PlantError::param(field, v, "finite and >= 0"))
    }
}

pub(crate) fn check_finite(field: &str, v: f64) -> Result<(), PlantError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(PlantError::param(field, v, "finite"))
    }
}

pub(crate) fn check_vec_finite(field: &str, v: &Vector3<f64>) -> Result<(), PlantError> {
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        check_finite(&format!("{field}.{c}"), v[k])?;
    }
    Ok(())
}

pub(crate) fn check_vec_pos(field: &str, v: &Vector3<f64>) -> Result<(), PlantError> {
    for (k, c) in ["x", "y", "z"].iter().enumerate() {
        check_pos(&format!("{field}.{c}"), v[k])?;
    }
    Ok(())
}
