//! Controllers by name, built from a scene's `[controller.<name>]` table.

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::de::DeserializeOwned;
use toml::Spanned;
use toml::de::{DeTable, DeValue, ValueDeserializer};

use super::api::Controller;
use super::builtin;
use crate::scene::{Scene, SceneError};

/// Builds a controller from its parameters.
pub type ControllerFactory =
    Arc<dyn Fn(&ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError> + Send + Sync>;

/// The controllers a scene may name.
#[derive(Clone)]
pub struct ControllerRegistry {
    entries: BTreeMap<String, (String, ControllerFactory)>,
}

impl Default for ControllerRegistry {
    fn default() -> Self {
        Self::builtin()
    }
}

impl std::fmt::Debug for ControllerRegistry {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list().entries(self.entries.keys()).finish()
    }
}

impl ControllerRegistry {
    /// A registry with no controllers.
    #[must_use]
    pub fn empty() -> Self {
        Self {
            entries: BTreeMap::new(),
        }
    }

    /// The built-in controllers.
    #[must_use]
    pub fn builtin() -> Self {
        let mut r = Self::empty();
        builtin::register_all(&mut r);
        r
    }

    /// Adds (or replaces) the controller `name`, with a one-line summary.
    pub fn register<F>(&mut self, name: &str, summary: &str, factory: F)
    where
        F: Fn(&ControllerParams<'_>) -> Result<Box<dyn Controller>, SceneError>
            + Send
            + Sync
            + 'static,
    {
        self.entries
            .insert(name.to_string(), (summary.to_string(), Arc::new(factory)));
    }

    /// Names and summaries of the registered controllers, sorted by name.
    pub fn list(&self) -> impl Iterator<Item = (&str, &str)> {
        self.entries
            .iter()
            .map(|(k, (s, _))| (k.as_str(), s.as_str()))
    }

    /// Builds the controller the scene names, checking its parameters; its
    /// random draws come from the scene's seed.
    pub fn build(&self, scene: &Scene) -> Result<Box<dyn Controller>, SceneError> {
        self.build_seeded(scene, scene.seed)
    }

    /// Builds the controller for a run with seed `run_seed` (each Monte
    /// Carlo run draws its own controller randomness).
    pub fn build_seeded(
        &self,
        scene: &Scene,
        run_seed: u64,
    ) -> Result<Box<dyn Controller>, SceneError> {
        let params = ControllerParams { scene, run_seed };
        let Some((_, factory)) = self.entries.get(&scene.controller.name) else {
            let known: Vec<&str> = self.entries.keys().map(String::as_str).collect();
            return Err(params.error(format!(
                "unknown controller `{}`; known controllers: {}",
                scene.controller.name,
                known.join(", ")
            )));
        };
        factory(&params)
    }
}

/// A scene's controller parameters, read with the same precise errors as
/// the rest of the scene.
pub struct ControllerParams<'a> {
    scene: &'a Scene,
    run_seed: u64,
}

impl<'a> ControllerParams<'a> {
    /// The scene the controller runs in.
    #[must_use]
    pub fn scene(&self) -> &'a Scene {
        self.scene
    }

    /// A seed for the controller's own random draws, derived from the run's
    /// seed (the scene's, or `twin run --seed`, or a Monte Carlo run's).
    #[must_use]
    pub fn seed(&self) -> u64 {
        crate::noise::derive_seed(self.run_seed, crate::noise::Stream::Controller as u64)
    }

    /// Reads the parameters into `T` (use `#[serde(deny_unknown_fields)]`).
    pub fn parse<T: DeserializeOwned>(&self) -> Result<T, SceneError> {
        let src = self.scene.source.as_str();
        let doc =
            DeTable::parse(src).map_err(|e| SceneError::from_toml(&self.scene.file, src, &e))?;
        let value: Spanned<DeValue<'_>> = self
            .table(doc.get_ref())
            .cloned()
            .ok_or_else(|| self.error("the controller parameters are missing"))?;
        T::deserialize(ValueDeserializer::from(value))
            .map_err(|e| SceneError::from_toml(&self.scene.file, src, &e))
    }

    fn table<'d>(&self, doc: &'d DeTable<'a>) -> Option<&'d Spanned<DeValue<'a>>> {
        match doc.get("controller")?.get_ref() {
            DeValue::Table(t) => t.get(self.scene.controller.name.as_str()),
            _ => None,
        }
    }

    /// An error about the controller as a whole.
    #[must_use]
    pub fn error(&self, message: impl Into<String>) -> SceneError {
        let s = self.scene;
        SceneError::at(&s.file, &s.source, s.controller.span.clone(), None, message)
    }

    /// An error about the parameter `key` (at its value in the file).
    #[must_use]
    pub fn error_at(&self, key: &str, message: impl Into<String>) -> SceneError {
        let s = self.scene;
        let span = DeTable::parse(&s.source).ok().and_then(|doc| {
            match self.table(doc.get_ref())?.get_ref() {
                DeValue::Table(t) => t.get(key).map(Spanned::span),
                _ => None,
            }
        });
        match span {
            Some(span) => SceneError::at(&s.file, &s.source, span, None, message),
            None => self.error(message),
        }
    }
}
