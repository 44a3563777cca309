//! `studio policy`: the policy graph format — its JSON Schema, and checking a file.

use std::path::PathBuf;

use crate::eval::read_policy;

/// The policy graph format.
#[derive(clap::Subcommand, Debug)]
pub enum Args {
    /// Print the JSON Schema of policy graphs.
    Schema,
    /// Check a policy graph file; print it as Graphviz DOT with --dot.
    Check {
        file: PathBuf,
        #[arg(long)]
        dot: bool,
    },
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args {
        Args::Schema => println!("{}", lfd::policy::policy_graph_schema()),
        Args::Check { file, dot } => {
            let g = read_policy(&file)?;
            if dot {
                print!("{}", g.to_dot());
            } else {
                println!(
                    "{}: valid, version {}, {} nodes, {} edges",
                    file.display(),
                    g.version,
                    g.nodes.len(),
                    g.edges.len()
                );
            }
        }
    }
    Ok(())
}
