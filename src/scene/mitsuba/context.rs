//! Reading Mitsuba XML properties: `$name` substitution, typed properties, colours,
//! points and `<transform>` chains, with file-and-line errors and warnings.

use crate::color::Rgb;
use crate::error::{InputError, InputResult};
use glam::{Mat4, Vec3};
use roxmltree::{Document, Node};
use std::collections::HashMap;
use std::path::Path;

/// Parser state shared by the element readers.
pub(super) struct Ctx<'a> {
    pub path: &'a Path,
    pub doc: &'a Document<'a>,
    pub defaults: HashMap<String, String>,
    pub ids: HashMap<String, Node<'a, 'a>>,
    pub warnings: Vec<String>,
}

impl<'a> Ctx<'a> {
    pub fn line(&self, n: Node) -> usize {
        self.doc.text_pos_at(n.range().start).row as usize
    }
    pub fn err(&self, n: Node, msg: impl Into<String>) -> InputError {
        InputError::at_line(self.path, self.line(n), msg.into())
    }
    pub fn warn(&mut self, n: Node, msg: impl Into<String>) {
        let m = format!(
            "{}:{}: warning: {}",
            self.path.display(),
            self.line(n),
            msg.into()
        );
        self.warnings.push(m);
    }
    /// An attribute with `$name` substituted.
    pub fn attr(&self, n: Node, key: &str) -> Option<String> {
        let v = n.attribute(key)?;
        let mut out = v.to_string();
        for (k, val) in &self.defaults {
            out = out.replace(&format!("${k}"), val);
        }
        Some(out)
    }
    /// The element a `<ref id=...>` names, which must be a `<tag>`.
    pub fn deref(&self, r: Node<'a, 'a>, tag: &str) -> InputResult<Node<'a, 'a>> {
        let id = self.attr(r, "id").unwrap_or_default();
        let target = *self
            .ids
            .get(&id)
            .ok_or_else(|| self.err(r, format!("unknown id '{id}'")))?;
        if !target.has_tag_name(tag) {
            return Err(self.err(r, format!("id '{id}' is not a {tag}")));
        }
        Ok(target)
    }
    /// Child property `<TYPE name="NAME" value=...>`.
    pub fn prop(&self, n: Node<'a, 'a>, name: &str) -> Option<Node<'a, 'a>> {
        n.children()
            .find(|c| c.is_element() && c.attribute("name") == Some(name))
    }
    /// A numeric property `<float|integer name="NAME" value=...>`, or `default`.
    fn number<T: std::str::FromStr>(
        &self,
        n: Node<'a, 'a>,
        name: &str,
        default: T,
        what: &str,
    ) -> InputResult<T> {
        match self.prop(n, name) {
            None => Ok(default),
            Some(p) => {
                let v = self.attr(p, "value").unwrap_or_default();
                v.trim()
                    .parse()
                    .map_err(|_| self.err(p, format!("'{name}': '{v}' is not {what}")))
            }
        }
    }
    pub fn float(&self, n: Node<'a, 'a>, name: &str, default: f32) -> InputResult<f32> {
        self.number(n, name, default, "a number")
    }
    pub fn int(&self, n: Node<'a, 'a>, name: &str, default: i64) -> InputResult<i64> {
        self.number(n, name, default, "an integer")
    }
    pub fn boolean(&self, n: Node<'a, 'a>, name: &str, default: bool) -> bool {
        self.prop(n, name)
            .and_then(|p| self.attr(p, "value"))
            .map_or(default, |v| v.trim() == "true")
    }
    pub fn numbers(&self, n: Node, v: &str) -> InputResult<Vec<f32>> {
        v.split(|c: char| c == ',' || c.is_whitespace())
            .filter(|t| !t.is_empty())
            .map(|t| {
                t.parse::<f32>()
                    .map_err(|_| self.err(n, format!("'{t}' is not a number")))
            })
            .collect()
    }
    pub fn rgb(&mut self, n: Node<'a, 'a>, name: &str, default: Rgb) -> InputResult<Rgb> {
        let Some(p) = self.prop(n, name) else {
            return Ok(default);
        };
        match p.tag_name().name() {
            "rgb" | "spectrum" | "float" => {
                let v = self.attr(p, "value").unwrap_or_default();
                let x = self.numbers(p, &v)?;
                match x.len() {
                    1 => Ok(Rgb::splat(x[0])),
                    3 => Ok(Rgb::new(x[0], x[1], x[2])),
                    _ => Err(self.err(p, format!("'{name}': expected 1 or 3 numbers"))),
                }
            }
            other => {
                let d = default.to_array();
                self.warn(
                    p,
                    format!("'{name}' given as <{other}> is not supported yet: substituted {d:?}"),
                );
                Ok(default)
            }
        }
    }
    pub fn point(&self, n: Node) -> InputResult<Vec3> {
        if let Some(v) = self.attr(n, "value") {
            let x = self.numbers(n, &v)?;
            if x.len() == 3 {
                return Ok(Vec3::new(x[0], x[1], x[2]));
            }
            if x.len() == 1 {
                return Ok(Vec3::splat(x[0]));
            }
        }
        let c = |k: &str, d: f32| -> InputResult<f32> {
            match self.attr(n, k) {
                Some(v) => v
                    .trim()
                    .parse()
                    .map_err(|_| self.err(n, format!("'{k}': not a number"))),
                None => Ok(d),
            }
        };
        Ok(Vec3::new(c("x", 0.0)?, c("y", 0.0)?, c("z", 0.0)?))
    }

    /// `<transform>`: each element applied after the previous ones.
    pub fn transform(&self, t: Node) -> InputResult<Mat4> {
        let mut m = Mat4::IDENTITY;
        for c in t.children().filter(|c| c.is_element()) {
            let step = match c.tag_name().name() {
                "matrix" => {
                    let v = self.numbers(c, &self.attr(c, "value").unwrap_or_default())?;
                    if v.len() != 16 {
                        return Err(self.err(c, "matrix needs 16 numbers"));
                    }
                    Mat4::from_cols_array(&v.try_into().expect("16")).transpose()
                }
                "translate" => Mat4::from_translation(self.point(c)?),
                "scale" => Mat4::from_scale(self.scale(c)?),
                "rotate" => {
                    let axis = self.point(c)?;
                    let angle: f32 = self
                        .attr(c, "angle")
                        .and_then(|a| a.trim().parse().ok())
                        .unwrap_or(0.0);
                    if axis.length_squared() == 0.0 {
                        return Err(self.err(c, "rotation axis is zero"));
                    }
                    Mat4::from_axis_angle(axis.normalize(), angle.to_radians())
                }
                "lookat" | "lookAt" => self.look_at(c)?,
                other => {
                    return Err(self.err(c, format!("unsupported transform element <{other}>")));
                }
            };
            m = step * m;
        }
        if !m.is_finite() || m.determinant() == 0.0 {
            return Err(self.err(t, "transform is singular or not finite"));
        }
        Ok(m)
    }

    /// A `<scale>`: `value` (one number or three), or `x` / `y` / `z` (1 where absent).
    fn scale(&self, c: Node) -> InputResult<Vec3> {
        match self.attr(c, "value") {
            Some(v) => {
                let x = self.numbers(c, &v)?;
                match x.len() {
                    1 => Ok(Vec3::splat(x[0])),
                    3 => Ok(Vec3::new(x[0], x[1], x[2])),
                    _ => Err(self.err(c, "scale needs 1 or 3 numbers")),
                }
            }
            None => {
                let k = |key: &str| -> InputResult<f32> {
                    match self.attr(c, key) {
                        Some(v) => v
                            .trim()
                            .parse()
                            .map_err(|_| self.err(c, format!("scale '{key}': not a number"))),
                        None => Ok(1.0),
                    }
                };
                Ok(Vec3::new(k("x")?, k("y")?, k("z")?))
            }
        }
    }

    /// A `<lookat>`: the camera-to-world frame at `origin` looking at `target`, `up` (+y
    /// when absent) in its yz plane.
    fn look_at(&self, c: Node) -> InputResult<Mat4> {
        let get = |k: &str| -> InputResult<Vec3> {
            let v = self
                .attr(c, k)
                .ok_or_else(|| self.err(c, format!("lookat needs '{k}'")))?;
            let x = self.numbers(c, &v)?;
            if x.len() != 3 {
                return Err(self.err(c, format!("lookat '{k}' needs 3 numbers")));
            }
            Ok(Vec3::new(x[0], x[1], x[2]))
        };
        let (o, target) = (get("origin")?, get("target")?);
        let up = if c.attribute("up").is_some() {
            get("up")?
        } else {
            Vec3::Y
        };
        let dir = (target - o).normalize();
        let left = up.normalize().cross(dir).normalize();
        let new_up = dir.cross(left);
        Ok(Mat4::from_cols(
            left.extend(0.0),
            new_up.extend(0.0),
            dir.extend(0.0),
            o.extend(1.0),
        ))
    }

    pub fn to_world(&self, n: Node<'a, 'a>) -> InputResult<Mat4> {
        match n.children().find(|c| c.has_tag_name("transform")) {
            Some(t) => self.transform(t),
            None => Ok(Mat4::IDENTITY),
        }
    }
}
