//! Which API generation a script is written against, from its source.
//!
//! A script is v1 when it uses names only the classic API has (such as
//! `call_at_scripts_end` or `create_unicycle_barrier_certificate`) and none
//! that only V2 has (such as `debug` or `create_uni_barrier_certificate`);
//! otherwise it is V2, the default. Comments and string literals are not
//! looked at.

use twin_core::checks::ApiGeneration;

/// Names of the classic API that V2 does not have.
const V1_ONLY: &[&str] = &[
    "call_at_scripts_end",
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_single_integrator_barrier_certificate2",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate2",
    "create_unicycle_differential_drive_barrier_certificate",
    "create_unicycle_differential_drive_barrier_certificate_with_boundary",
    "create_clf_unicycle_position_controller",
    "create_clf_unicycle_pose_controller",
    "create_hybrid_unicycle_pose_controller",
    "create_uni_to_si_dynamics",
    "cycle_GL",
    "generate_initial_conditions",
    "at_pose",
    "at_position",
    "determine_marker_size",
];

/// Names of V2 that the classic API does not have.
const V2_ONLY: &[&str] = &[
    "debug",
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
    "create_pose_controller_hybrid",
    "create_pose_controller_clf",
    "create_pose_parking_controller_clf",
    "create_pose_parking_controller_hybrid",
    "create_uni_position_controller",
    "create_uni_to_si_mapping",
    "cycleGL",
    "generate_random_poses",
    "generate_random_positions",
    "generate_initial_poses",
    "create_at_pose",
    "create_at_position",
    "skip_initialization",
    "_axes_handle",
];

/// What the source says, with the names that decided it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Detection {
    pub api: ApiGeneration,
    pub v1_names: Vec<String>,
    pub v2_names: Vec<String>,
}

/// The API generation `source` is written against.
#[must_use]
pub fn detect(source: &str) -> Detection {
    let mut v1 = Vec::new();
    let mut v2 = Vec::new();
    for ident in identifiers(source) {
        if V1_ONLY.contains(&ident) && !v1.iter().any(|n: &String| n == ident) {
            v1.push(ident.to_string());
        }
        if V2_ONLY.contains(&ident) && !v2.iter().any(|n: &String| n == ident) {
            v2.push(ident.to_string());
        }
    }
    let api = if !v1.is_empty() && v2.is_empty() {
        ApiGeneration::V1
    } else {
        ApiGeneration::V2
    };
    Detection {
        api,
        v1_names: v1,
        v2_names: v2,
    }
}

/// The identifiers of Python source, outside comments and strings.
fn identifiers(src: &str) -> Vec<&str> {
    let b = src.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        if c == b'#' {
            while i < b.len() && b[i] != b'\n' {
                i += 1;
            }
        } else if c == b'"' || c == b'\'' {
            let triple = b.get(i..i + 3) == Some(&[c, c, c]);
            i += if triple { 3 } else { 1 };
            while i < b.len() {
                if b[i] == b'\\' {
                    i += 2;
                } else if triple && b.get(i..i + 3) == Some(&[c, c, c]) {
                    i += 3;
                    break;
                } else if !triple && (b[i] == c || b[i] == b'\n') {
                    i += 1;
                    break;
                } else {
                    i += 1;
                }
            }
        } else if c == b'_' || c.is_ascii_alphabetic() {
            let start = i;
            while i < b.len() && (b[i] == b'_' || b[i].is_ascii_alphanumeric()) {
                i += 1;
            }
            out.push(&src[start..i]);
        } else {
            i += 1;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_script_is_v1() {
        let src = "import rps.robotarium as robotarium\n\
                   from rps.utilities.barrier_certificates import *\n\
                   r = robotarium.Robotarium(number_of_robots=4, show_figure=False)\n\
                   si_barrier_cert = create_single_integrator_barrier_certificate()\n\
                   r.call_at_scripts_end()\n";
        let d = detect(src);
        assert_eq!(d.api, ApiGeneration::V1);
        assert_eq!(
            d.v1_names,
            [
                "create_single_integrator_barrier_certificate",
                "call_at_scripts_end"
            ]
        );
    }

    #[test]
    fn current_script_is_v2_and_mixed_defaults_to_v2() {
        assert_eq!(detect("r.debug()\n").api, ApiGeneration::V2);
        assert_eq!(detect("x = 1\n").api, ApiGeneration::V2);
        let mixed = detect("r.call_at_scripts_end()\nr.debug()\n");
        assert_eq!(mixed.api, ApiGeneration::V2);
        assert_eq!((mixed.v1_names.len(), mixed.v2_names.len()), (1, 1));
    }

    #[test]
    fn comments_and_strings_do_not_count() {
        let src = "# r.call_at_scripts_end() in v1\n\
                   print('call_at_scripts_end')\n\
                   s = \"\"\"cycle_GL\n at_pose\"\"\"\n\
                   r.step()\n";
        let d = detect(src);
        assert_eq!(d.api, ApiGeneration::V2);
        assert!(d.v1_names.is_empty(), "{:?}", d.v1_names);
    }
}
