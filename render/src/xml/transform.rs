//! `<transform>`: Mitsuba's `translate`, `rotate` (degrees about an axis), `scale`,
//! `matrix` (row-major, 4×4 or 3×3) and `lookat`; each operation is applied after the
//! previous ones (M = op_n ⋯ op_1), as in Mitsuba.

use glam::{DAffine3, DMat3, DMat4, DVec3};
use roxmltree::Node;

use super::Reader;
use crate::error::SceneError;
use crate::math::Transform;
use crate::scene::look_at;

impl Reader<'_> {
    /// Parse the children of a `<transform>` element.
    pub(crate) fn transform(&self, node: Node) -> Result<Transform, SceneError> {
        let mut m = DAffine3::IDENTITY;
        for c in node.children().filter(|c| c.is_element()) {
            let line = self.line(c);
            let op = match c.tag_name().name() {
                "translate" => {
                    let v = if self.attr(c, "value")?.is_some() {
                        match self.numbers(c, "value")?[..] {
                            [x, y, z] => DVec3::new(x, y, z),
                            _ => return Err(SceneError::at(line, "<translate value> needs 3 numbers")),
                        }
                    } else {
                        self.xyz(c, 0.0)?
                    };
                    DAffine3::from_translation(v)
                }
                "scale" => {
                    let v = if self.attr(c, "value")?.is_some() {
                        let v = self.numbers(c, "value")?;
                        match v.len() {
                            1 => DVec3::splat(v[0]),
                            3 => DVec3::new(v[0], v[1], v[2]),
                            _ => return Err(SceneError::at(line, "<scale value> needs 1 or 3 numbers")),
                        }
                    } else {
                        self.xyz(c, 1.0)?
                    };
                    DAffine3::from_scale(v)
                }
                "rotate" => {
                    let axis = if self.attr(c, "value")?.is_some() {
                        let v = self.numbers(c, "value")?;
                        if v.len() != 3 {
                            return Err(SceneError::at(line, "<rotate value> needs 3 numbers (the axis)"));
                        }
                        DVec3::new(v[0], v[1], v[2])
                    } else {
                        self.xyz(c, 0.0)?
                    };
                    let angle = self.number(c, "angle")?.ok_or_else(|| SceneError::at(line, "<rotate> needs 'angle'"))?;
                    if axis.length() == 0.0 {
                        return Err(SceneError::at(line, "<rotate> axis is zero"));
                    }
                    DAffine3::from_axis_angle(axis.normalize(), angle.to_radians())
                }
                "matrix" => {
                    let v = self.numbers(c, "value")?;
                    match v.len() {
                        16 => {
                            let mm = DMat4::from_cols_array(&v.clone().try_into().unwrap()).transpose();
                            if mm.row(3) != glam::DVec4::new(0.0, 0.0, 0.0, 1.0) {
                                return Err(SceneError::at(line, "projective <matrix> is not supported (last row must be 0 0 0 1)"));
                            }
                            DAffine3::from_mat4(mm)
                        }
                        9 => DAffine3::from_mat3(DMat3::from_cols_array(&v.clone().try_into().unwrap()).transpose()),
                        n => return Err(SceneError::at(line, format!("<matrix> needs 16 or 9 numbers, found {n}"))),
                    }
                }
                "lookat" => {
                    let get = |name: &str| -> Result<DVec3, SceneError> {
                        let v = self.numbers(c, name)?;
                        if v.len() != 3 {
                            return Err(SceneError::at(line, format!("<lookat {name}> needs 3 numbers")));
                        }
                        Ok(DVec3::new(v[0], v[1], v[2]))
                    };
                    let (o, t) = (get("origin")?, get("target")?);
                    let up = if self.attr(c, "up")?.is_some() { get("up")? } else { DVec3::Y };
                    look_at(o, t, up)
                        .ok_or_else(|| SceneError::at(line, "degenerate <lookat> (origin = target, or up parallel to the view)"))?
                        .m
                }
                other => return Err(SceneError::at(line, format!("unknown transform operation <{other}>"))),
            };
            m = op * m;
        }
        Transform::new(m).ok_or_else(|| SceneError::at(self.line(node), "singular transform"))
    }

    fn xyz(&self, c: Node, default: f64) -> Result<DVec3, SceneError> {
        Ok(DVec3::new(
            self.number(c, "x")?.unwrap_or(default),
            self.number(c, "y")?.unwrap_or(default),
            self.number(c, "z")?.unwrap_or(default),
        ))
    }
}
