//! `studio tasks`: the tasks under the tasks folder, and what is wrong with the ones that do
//! not load.

use super::args::TasksDir;
use crate::tasks::load_tasks;

/// List the tasks (task files under assets/tasks or --tasks-dir).
#[derive(clap::Args, Debug)]
pub struct Args {
    #[command(flatten)]
    tasks: TasksDir,
    #[arg(long)]
    json: bool,
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    let dir = args.tasks.path();
    let mut ok = Vec::new();
    let mut failed = false;
    for r in load_tasks(&dir) {
        match r {
            Ok(t) => ok.push(t),
            Err(e) => {
                failed = true;
                eprintln!("error: {e}");
            }
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&ok)?);
    } else {
        for t in &ok {
            let variants: Vec<&str> = t.file.variants.iter().map(|v| v.name.as_str()).collect();
            println!(
                "{:<20} {:<16} variants: {}",
                t.file.name,
                t.file.profile,
                variants.join(", ")
            );
        }
    }
    if failed {
        anyhow::bail!("some tasks in {} did not load (see above)", dir.display());
    }
    Ok(())
}
