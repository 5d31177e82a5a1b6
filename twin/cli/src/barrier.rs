//! `twin barrier`: one safety-filter call, JSON in on stdin, JSON out on
//! stdout, for users debugging a controller. The format is documented in
//! the README ("Debugging a controller against the barriers").

use std::io::Read;

use crate::Failure;

pub fn barrier() -> Result<(), Failure> {
    let mut input = String::new();
    std::io::stdin()
        .read_to_string(&mut input)
        .map_err(|e| Failure::input(format!("cannot read stdin: {e}")))?;
    let output =
        twin_barrier::run_json(&input).map_err(|e| Failure::input(format!("twin barrier: {e}")))?;
    println!("{output}");
    Ok(())
}
