//! The Rust side of the pytest suite's bit-for-bit checks (`python/tests/test_model.rs`): reads a model
//! and states (one `x,y[,z]` per line on stdin), prints `model::Model::velocity` and `jacobian` at each
//! towards the model's goal as Rust's shortest round-trip decimals (`{:?}`), which Python's `float`
//! parses back to the same doubles.
//!
//! `cargo run -p cdsp-python --example rust_reference -- MODEL.mcap < states.csv`

use std::io::BufRead;
use std::path::PathBuf;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path: PathBuf = std::env::args_os()
        .nth(1)
        .ok_or("usage: rust_reference MODEL.mcap < states.csv")?
        .into();
    let model = model::Model::load(&path)?;
    let n = model.dim();
    for line in std::io::stdin().lock().lines() {
        let x: Vec<f64> = line?
            .split(',')
            .map(|v| v.trim().parse())
            .collect::<Result<_, _>>()?;
        if x.len() != n {
            return Err(format!("a state has {} coordinates, the model {n}", x.len()).into());
        }
        let mut v = vec![0.0; n];
        let mut j = vec![0.0; n * n];
        model.velocity(&x, model.goal(), &mut v);
        model.jacobian(&x, model.goal(), &mut j);
        let text: Vec<String> = v.iter().chain(&j).map(|c| format!("{c:?}")).collect();
        println!("{}", text.join(","));
    }
    Ok(())
}
