//! Light groups: which lights switch and dim together (a lighting designer's
//! "light scenes", DIALux's light scenes, AGi32's switching).
//!
//! Every light is in one group: an emitting face (its object's `group`, else
//! its material's), a point or spot light, a luminaire, and the sky
//! (`sky_group`). A light that names none is in [`DEFAULT_GROUP`]. Radiosity
//! is linear in the emission, so a scene of several groups is solved once per
//! group with only that group's lights on, and any weighted sum of those
//! solutions (a [`Mix`], `--mix desk=0.5,ceiling=1`) is the solution of the
//! scene with each group's lights dimmed by its weight, without solving again.

use crate::error::{Error, Result};
use std::collections::BTreeSet;

/// The group of every light that names none.
pub const DEFAULT_GROUP: &str = "default";

/// The scene's light groups and which group each light is in.
///
/// Invariant: `names` is sorted, each name once, never empty; every index
/// below is into it.
#[derive(Clone, Debug, PartialEq)]
pub struct LightGroups {
    /// Group names, sorted; a group's index here is its id.
    pub names: Vec<String>,
    /// Per scene material ([`super::Scene::materials`]): the group it names.
    materials: Vec<Option<u32>>,
    /// Per scene object ([`super::Scene::objects`]): the group it names,
    /// which wins over its materials'.
    objects: Vec<Option<u32>>,
    /// Per point light ([`super::Scene::point_lights`]): its group.
    point_lights: Vec<u32>,
    /// The sky's group.
    sky: u32,
    /// The index of [`DEFAULT_GROUP`] (or 0 when no light is in it).
    default: u32,
}

impl Default for LightGroups {
    /// One group, [`DEFAULT_GROUP`], holding every light.
    fn default() -> Self {
        Self {
            names: vec![DEFAULT_GROUP.to_owned()],
            materials: Vec::new(),
            objects: Vec::new(),
            point_lights: Vec::new(),
            sky: 0,
            default: 0,
        }
    }
}

/// The groups the scene file names, by what names them, before they are
/// resolved to indices ([`LightGroups::resolved`]).
pub struct GroupNames<'a> {
    /// Per material: its name, whether it emits, the group it names.
    pub materials: Vec<(&'a str, bool, Option<&'a str>)>,
    /// Per object: its name, whether any of its faces emits, the group it names.
    pub objects: Vec<(&'a str, bool, Option<&'a str>)>,
    /// Per point light: what names it in messages (`lights[2]`), its group.
    pub point_lights: Vec<(String, Option<&'a str>)>,
    /// Whether the scene has a sky, and the group it names (`sky_group`).
    pub sky: (bool, Option<&'a str>),
    /// Per object: for each of its faces that emits, its material's index.
    pub emitting_faces: Vec<Vec<usize>>,
}

/// Checks a group name as the scene file or `--mix` gives it: non-empty,
/// without the `=` and `,` that `--mix` separates with, and without spaces at
/// its ends (which `--mix` would not keep).
pub fn check_name(name: &str, who: &str) -> Result<()> {
    let problem = if name.is_empty() {
        "is empty"
    } else if name.contains(['=', ',']) {
        "contains '=' or ',' (they separate groups and weights in --mix)"
    } else if name.trim() != name {
        "starts or ends with white space"
    } else {
        return Ok(());
    };
    Err(Error::invalid(
        who,
        format!("group name '{name}' {problem}"),
    ))
}

impl LightGroups {
    /// Resolves and checks the names: each well formed, a group on a material
    /// or an object only where something emits, `sky_group` only with a sky.
    pub fn resolved(given: &GroupNames) -> Result<Self> {
        for (name, emits, group) in &given.materials {
            if let Some(g) = group {
                let who = format!("material '{name}'");
                check_name(g, &who)?;
                if !emits {
                    return Err(Error::invalid(
                        who,
                        format!(
                            "group '{g}': the material emits nothing (give it an `emission`, or leave `group` out)"
                        ),
                    ));
                }
            }
        }
        for (name, emits, group) in &given.objects {
            if let Some(g) = group {
                let who = format!("object '{name}'");
                check_name(g, &who)?;
                if !emits {
                    return Err(Error::invalid(
                        who,
                        format!(
                            "group '{g}': none of the object's faces emits (its materials have no `emission`)"
                        ),
                    ));
                }
            }
        }
        for (who, group) in &given.point_lights {
            if let Some(g) = group {
                check_name(g, who)?;
            }
        }
        match given.sky {
            (false, Some(g)) => {
                return Err(Error::invalid(
                    "sky_group",
                    format!(
                        "group '{g}' for a sky the scene does not have (add `sky`, or leave `sky_group` out)"
                    ),
                ));
            }
            (true, Some(g)) => check_name(g, "sky_group")?,
            _ => {}
        }
        // The groups that hold a light; the default one when a light names none.
        let mut used = BTreeSet::new();
        for (o, faces) in given.emitting_faces.iter().enumerate() {
            for &m in faces {
                let group = given.objects.get(o).and_then(|x| x.2);
                let group = group.or(given.materials.get(m).and_then(|x| x.2));
                used.insert(group.unwrap_or(DEFAULT_GROUP));
            }
        }
        for (_, g) in &given.point_lights {
            used.insert(g.unwrap_or(DEFAULT_GROUP));
        }
        if given.sky.0 {
            used.insert(given.sky.1.unwrap_or(DEFAULT_GROUP));
        }
        if used.is_empty() {
            // Nothing lights it (a bare model gets the white sky later).
            used.insert(DEFAULT_GROUP);
        }
        let names: Vec<String> = used.iter().map(|s| s.to_string()).collect();
        let index = |g: &str| names.iter().position(|n| n == g).map(|i| i as u32);
        let default = index(DEFAULT_GROUP).unwrap_or(0);
        let named = |g: Option<&str>| g.and_then(index);
        Ok(Self {
            materials: given.materials.iter().map(|m| named(m.2)).collect(),
            objects: given.objects.iter().map(|o| named(o.2)).collect(),
            point_lights: given
                .point_lights
                .iter()
                .map(|(_, g)| named(*g).unwrap_or(default))
                .collect(),
            sky: named(given.sky.1).unwrap_or(default),
            default,
            names,
        })
    }

    /// How many groups there are (at least 1).
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Never: a scene has at least one group.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// The group of the faces of object `object` made of material
    /// `material`: the object's, else the material's, else the default.
    pub fn face(&self, object: u32, material: u32) -> u32 {
        let of = |v: &[Option<u32>], i: u32| v.get(i as usize).copied().flatten();
        of(&self.objects, object)
            .or(of(&self.materials, material))
            .unwrap_or(self.default)
    }

    /// The group of point light `light`.
    pub fn point_light(&self, light: usize) -> u32 {
        self.point_lights
            .get(light)
            .copied()
            .unwrap_or(self.default)
    }

    /// The sky's group.
    pub fn sky(&self) -> u32 {
        self.sky
    }

    /// The names, joined for messages: `ceiling, desk`.
    pub fn listed(&self) -> String {
        self.names.join(", ")
    }
}

/// A light scene: a weight per named group, as `--mix desk=0.5,ceiling=1`
/// gives it. Groups it does not name are off (weight 0): a mix lists what is
/// on, as a light scene does.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Mix {
    /// (group, weight) in the order given, each group once, weights finite and ≥ 0.
    pub weights: Vec<(String, f32)>,
}

impl Mix {
    /// Parses `name=w,name=w` (spaces around names and numbers are ignored).
    /// `flag` names the source in errors (`--mix`).
    pub fn parse(text: &str, flag: &str) -> Result<Self> {
        let mut weights: Vec<(String, f32)> = Vec::new();
        for part in text.split(',') {
            let Some((name, w)) = part.split_once('=') else {
                return Err(Error::invalid(
                    flag,
                    format!(
                        "'{}' is not GROUP=WEIGHT (e.g. --mix desk=0.5,ceiling=1)",
                        part.trim()
                    ),
                ));
            };
            let name = name.trim();
            check_name(name, flag)?;
            let weight: f32 = w.trim().parse().map_err(|_| {
                Error::invalid(
                    flag,
                    format!("group '{name}': weight '{}' is not a number", w.trim()),
                )
            })?;
            if !(weight.is_finite() && weight >= 0.0) {
                return Err(Error::invalid(
                    flag,
                    format!("group '{name}': weight {weight} must be finite and ≥ 0"),
                ));
            }
            if weights.iter().any(|(n, _)| n == name) {
                return Err(Error::invalid(
                    flag,
                    format!("group '{name}' is given twice"),
                ));
            }
            weights.push((name.to_owned(), weight));
        }
        Ok(Self { weights })
    }

    /// The weight of every one of `groups`, in its order: the named ones as
    /// given, the others 0. An unknown name is an error listing the groups.
    pub fn per_group(&self, groups: &[String], flag: &str) -> Result<Vec<f32>> {
        let mut out = vec![0.0; groups.len()];
        for (name, w) in &self.weights {
            let Some(i) = groups.iter().position(|g| g == name) else {
                return Err(Error::invalid(
                    flag,
                    format!(
                        "no light group '{name}' (the groups are: {})",
                        groups.join(", ")
                    ),
                ));
            };
            out[i] = *w;
        }
        if out.iter().all(|w| *w == 0.0) {
            return Err(Error::invalid(
                flag,
                format!(
                    "every group is at weight 0: nothing would be lit (the groups are: {})",
                    groups.join(", ")
                ),
            ));
        }
        Ok(out)
    }

    /// `desk × 0.5, ceiling × 1; off: default` for messages and reports.
    pub fn describe(&self, groups: &[String]) -> String {
        let on: Vec<String> = self
            .weights
            .iter()
            .map(|(n, w)| format!("{n} × {w}"))
            .collect();
        let off: Vec<&str> = groups
            .iter()
            .filter(|g| !self.weights.iter().any(|(n, _)| n == *g))
            .map(String::as_str)
            .collect();
        if off.is_empty() {
            on.join(", ")
        } else {
            format!("{}; off: {}", on.join(", "), off.join(", "))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn groups(names: &[&str]) -> Vec<String> {
        names.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn a_mix_names_weights_and_the_groups_it_leaves_off_are_zero() {
        let mix = Mix::parse(" desk = 0.5,ceiling=1", "--mix").unwrap();
        let all = groups(&["ceiling", "default", "desk"]);
        assert_eq!(mix.per_group(&all, "--mix").unwrap(), vec![1.0, 0.0, 0.5]);
        assert_eq!(mix.describe(&all), "desk × 0.5, ceiling × 1; off: default");
    }

    #[test]
    fn bad_mixes_are_refused_with_what_is_wrong() {
        let all = groups(&["ceiling", "desk"]);
        let err = |text: &str| match Mix::parse(text, "--mix") {
            Err(e) => e.to_string(),
            Ok(m) => m.per_group(&all, "--mix").unwrap_err().to_string(),
        };
        let cases = [
            ("desk", "not GROUP=WEIGHT"),
            ("desk=-1", "must be finite and ≥ 0"),
            ("desk=nan", "must be finite and ≥ 0"),
            ("desk=inf", "must be finite and ≥ 0"),
            ("desk=bright", "is not a number"),
            ("=1", "is empty"),
            ("desk=1,desk=2", "given twice"),
            (
                "lamp=1",
                "no light group 'lamp' (the groups are: ceiling, desk)",
            ),
            ("desk=0", "every group is at weight 0"),
            ("desk=1,", "not GROUP=WEIGHT"),
        ];
        for (text, says) in cases {
            let e = err(text);
            assert!(e.starts_with("--mix: ") && e.contains(says), "{text}: {e}");
        }
        assert_eq!(cases.len(), 10);
    }

    #[test]
    fn group_names_are_checked() {
        for bad in ["", "a=b", "a,b", " a", "a "] {
            assert!(check_name(bad, "lights[0]").is_err(), "'{bad}'");
        }
        assert!(check_name("desk lamps", "lights[0]").is_ok());
    }
}
