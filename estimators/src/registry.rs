//! An open set of derivative terms, keyed by name.
//!
//! Programs that link isopath register their own terms beside the built-in ones, so that
//! a command line's `--terms interior,relaxed` can name either. The built-in terms are
//! registered through the same [`TermRegistry::register`] call as a user's
//! (docs/architecture.md, "How to add an estimator").

use std::sync::Arc;

use crate::interior::InteriorTerm;
use crate::primary::PrimaryTerm;
use crate::secondary::SecondaryTerm;
use crate::term::{Budget, DerivativeTerm, TermList};

/// The budget policy handed to every term constructor: how many boundary samples to draw
/// per interior sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TermOptions {
    /// Boundary samples per pixel for every interior sample per pixel.
    pub boundary_scale: f64,
    /// The primary term's share of `boundary_scale` (a primary sample traces two paths,
    /// a secondary one three, and silhouettes are shorter than shadow boundaries).
    pub primary_share: f64,
}

impl TermOptions {
    /// The preset for derivative images (validation): boundary terms get as many samples
    /// as the interior, so every term's noise is comparable.
    pub fn images() -> TermOptions {
        TermOptions { boundary_scale: 1.0, primary_share: 0.5 }
    }

    /// The preset for gradients (optimization): a boundary sample costs two or three path
    /// traces, so boundary terms get 1/8 of the interior's samples (on the sphere-floor
    /// benchmark scene the boundary terms at the full budget cost 3.6× and 8.7× a forward
    /// render; the README's performance section has the measurement).
    pub fn gradients() -> TermOptions {
        TermOptions { boundary_scale: 0.125, primary_share: 0.5 }
    }

    /// The same policy with another boundary scale.
    pub fn with_boundary_scale(self, boundary_scale: f64) -> TermOptions {
        TermOptions { boundary_scale, ..self }
    }

    /// The primary term's budget under this policy.
    pub fn primary_budget(&self) -> Budget {
        Budget::PerSpp(self.boundary_scale * self.primary_share)
    }

    /// The secondary term's budget under this policy.
    pub fn secondary_budget(&self) -> Budget {
        Budget::PerSpp(self.boundary_scale)
    }
}

impl Default for TermOptions {
    /// [`TermOptions::images`].
    fn default() -> Self {
        TermOptions::images()
    }
}

/// Builds a term under a budget policy.
pub type TermConstructor = Box<dyn Fn(&TermOptions) -> Arc<dyn DerivativeTerm> + Send + Sync>;

struct Entry {
    name: String,
    description: String,
    in_default_set: bool,
    build: TermConstructor,
}

/// Named term constructors, in registration order (the order terms are evaluated in).
pub struct TermRegistry {
    entries: Vec<Entry>,
}

impl TermRegistry {
    /// A registry with no terms.
    pub fn empty() -> TermRegistry {
        TermRegistry { entries: Vec::new() }
    }

    /// The registry of the built-in terms: `interior`, `primary`, `secondary`, all three in
    /// the default set.
    pub fn builtin() -> TermRegistry {
        let mut r = TermRegistry::empty();
        r.register("interior", "material-form replay of sampled paths (docs/math.md, Interior term)", true, |_| Arc::new(InteriorTerm));
        r.register("primary", "camera silhouettes of moving implicit surfaces (docs/math.md, Primary boundary term)", true, |o| {
            Arc::new(PrimaryTerm::with_budget(o.primary_budget()))
        });
        r.register(
            "secondary",
            "visibility boundaries between surface points: shadows, indirect (docs/math.md, Secondary boundary term)",
            true,
            |o| Arc::new(SecondaryTerm { budget: o.secondary_budget(), ..SecondaryTerm::default() }),
        );
        r
    }

    /// Add (or replace, when the name is taken) the term `name`. `in_default_set`: whether
    /// `all` and [`TermRegistry::default_set`] include it (an alternative estimator of a
    /// quantity another term already estimates should not be). Names are lower-case words
    /// without commas.
    pub fn register(
        &mut self,
        name: &str,
        description: &str,
        in_default_set: bool,
        build: impl Fn(&TermOptions) -> Arc<dyn DerivativeTerm> + Send + Sync + 'static,
    ) -> &mut Self {
        assert!(
            !name.is_empty() && !name.contains(',') && name != "all" && !name.contains(char::is_whitespace),
            "term name '{name}' must be a word other than 'all', without commas"
        );
        let entry = Entry { name: name.to_string(), description: description.to_string(), in_default_set, build: Box::new(build) };
        match self.entries.iter_mut().find(|e| e.name == name) {
            Some(e) => *e = entry,
            None => self.entries.push(entry),
        }
        self
    }

    /// The registered names with their descriptions, in registration order.
    pub fn names(&self) -> impl Iterator<Item = (&str, &str)> {
        self.entries.iter().map(|e| (e.name.as_str(), e.description.as_str()))
    }

    /// The term `name` built under `options`.
    pub fn create(&self, name: &str, options: &TermOptions) -> Result<Arc<dyn DerivativeTerm>, String> {
        Ok((self.entries[self.position(name)?].build)(options))
    }

    /// Every term of the default set, under `options`.
    pub fn default_set(&self, options: &TermOptions) -> TermList {
        self.entries.iter().filter(|e| e.in_default_set).map(|e| (e.build)(options)).collect()
    }

    /// The terms of a comma-separated list such as `interior,primary` (`all`: the default
    /// set), in registration order, each once. An empty list or an unknown name is an
    /// error naming the accepted values.
    pub fn parse(&self, list: &str, options: &TermOptions) -> Result<TermList, String> {
        let mut wanted = vec![false; self.entries.len()];
        let mut any = false;
        for name in list.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            any = true;
            if name == "all" {
                for (w, e) in wanted.iter_mut().zip(&self.entries) {
                    *w |= e.in_default_set;
                }
                continue;
            }
            wanted[self.position(name)?] = true;
        }
        if !any {
            return Err(format!("no term named (expected a comma-separated list of {} or all)", self.list_of_names()));
        }
        Ok(self.entries.iter().zip(wanted).filter(|(_, w)| *w).map(|(e, _)| (e.build)(options)).collect())
    }

    /// The index of the entry `name`, or an error naming the accepted values.
    fn position(&self, name: &str) -> Result<usize, String> {
        self.entries
            .iter()
            .position(|e| e.name == name)
            .ok_or_else(|| format!("unknown term '{name}' (expected {} or all)", self.list_of_names()))
    }

    fn list_of_names(&self) -> String {
        self.entries.iter().map(|e| e.name.as_str()).collect::<Vec<_>>().join(", ")
    }
}

impl Default for TermRegistry {
    /// [`TermRegistry::builtin`].
    fn default() -> Self {
        TermRegistry::builtin()
    }
}

/// The built-in terms named by `list` (see [`TermRegistry::parse`]) under `options`; a
/// shorthand for `TermRegistry::builtin().parse(list, options)`.
pub fn builtin_terms(list: &str, options: &TermOptions) -> Result<TermList, String> {
    TermRegistry::builtin().parse(list, options)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_keeps_registration_order_and_rejects_unknown_names() {
        let r = TermRegistry::builtin();
        let o = TermOptions::images();
        let names = |l: &TermList| l.iter().map(|t| t.name().to_string()).collect::<Vec<_>>();
        assert_eq!(names(&r.parse("secondary, interior", &o).unwrap()), ["interior", "secondary"]);
        assert_eq!(names(&r.parse("all,primary", &o).unwrap()), ["interior", "primary", "secondary"]);
        let e = r.parse("interior,relaxed", &o).unwrap_err();
        assert!(e.contains("'relaxed'") && e.contains("interior, primary, secondary"), "{e}");
        assert!(r.parse(" , ", &o).is_err());
    }

    #[test]
    fn user_terms_register_like_builtin_ones() {
        struct Nothing;
        impl DerivativeTerm for Nothing {
            fn name(&self) -> &str {
                "nothing"
            }
            fn prepare<'a>(&self, _: &'a crate::Context<'a>) -> Option<Box<dyn crate::PreparedTerm + 'a>> {
                None
            }
        }
        let mut r = TermRegistry::builtin();
        r.register("nothing", "contributes nothing", false, |_| Arc::new(Nothing));
        let o = TermOptions::gradients();
        assert_eq!(r.parse("all", &o).unwrap().len(), 3, "a term outside the default set is not in 'all'");
        assert_eq!(r.parse("primary,nothing", &o).unwrap()[1].name(), "nothing");
        assert!(r.names().any(|(n, d)| n == "nothing" && d == "contributes nothing"));
    }
}
