//! `twin check <scene>`: validate a scene without running it.

use std::path::PathBuf;

use clap::Args;
use twin_core::control::ControllerRegistry;
use twin_core::scene::Scene;

use crate::Failure;

#[derive(Args)]
pub struct CheckArgs {
    /// Scene files to check.
    #[arg(required = true)]
    scenes: Vec<PathBuf>,
}

pub fn check(args: &CheckArgs) -> Result<(), Failure> {
    let registry = ControllerRegistry::builtin();
    let mut failed = 0;
    for path in &args.scenes {
        match Scene::load(path).and_then(|scene| registry.build(&scene).map(|_| scene)) {
            Ok(scene) => println!(
                "{}: ok ({} robots, {} steps of {:.4} s, controller `{}`)",
                path.display(),
                scene.robots.len(),
                scene.steps(),
                scene.dt_s,
                scene.controller.name
            ),
            Err(e) => {
                eprintln!("{e}");
                failed += 1;
            }
        }
    }
    if failed > 0 {
        Err(Failure::input(format!(
            "{failed} of {} scenes have errors",
            args.scenes.len()
        )))
    } else {
        Ok(())
    }
}
