//! `studio generate`: task variants generated from a family's numbers (a puzzle's gaps and
//! ledges, a drawer's latch angle), written as a task folder that `--tasks-dir` reads, or the
//! repository's own scenes rewritten (`--repo`).

use std::path::PathBuf;

use crate::paths;
use crate::tasks::coffee::coffee_scenes;
use crate::tasks::fmb::fmb_scenes;
use crate::tasks::generate::{
    Includes, PUZZLE_VARIANTS, PuzzleFamily, drawer_repo_files, puzzle_scene, write_drawer,
    write_files, write_puzzle_family,
};
use crate::tasks::latch::latch_scenes;
use crate::tasks::lock::lock_scenes;
use crate::tasks::one_leg::one_leg_scenes;
use crate::tasks::{Span, parse_span};

/// Generate task variants.
#[derive(clap::Subcommand, Debug)]
pub enum Args {
    /// Insertion puzzles: `--count` drawn from the family's ranges from `--seed`, written as a
    /// task folder with the orange variant (for the demonstration) beside them.
    Puzzle {
        /// The task folder to write (created). Without it, `--repo` must be given.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Rewrite the repository's orange, green and blue scenes instead.
        #[arg(long)]
        repo: bool,
        #[arg(long, default_value_t = 2)]
        count: usize,
        /// Seed of the first variant (the next ones count up).
        #[arg(long, default_value_t = 1000)]
        seed: u64,
        /// Angle of ledge 1's gap from the entry key, degrees (range low..high).
        #[arg(long, default_value = "60..210")]
        gap1_deg: String,
        /// Turn from gap 1 to gap 2, degrees.
        #[arg(long, default_value = "60..210")]
        second_turn_deg: String,
        /// Depth of ledge 1 below the board top, m.
        #[arg(long, default_value = "0.025..0.045")]
        ledge1_depth_m: String,
        /// From ledge 1 to ledge 2, m.
        #[arg(long, default_value = "0.025..0.035")]
        ledge_spacing_m: String,
    },
    /// A drawer whose latch clears at `--latch-deg` of handle travel, written as a task folder
    /// with the silver variant (for the demonstration) beside it.
    Drawer {
        #[arg(long)]
        out: Option<PathBuf>,
        /// Rewrite the repository's silver and black scenes instead.
        #[arg(long)]
        repo: bool,
        #[arg(long, default_value_t = 17.0)]
        latch_deg: f64,
    },
    /// The door locks (Lock 1 and Lock 2, each in two mounting poses): the repository's scenes
    /// rewritten (`--repo`) or written into `--out`.
    Locks {
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        repo: bool,
    },
    /// The latches (four slots, knobs and looks): the repository's scenes rewritten (`--repo`)
    /// or written into `--out`.
    Latches {
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        repo: bool,
    },
    /// FurnitureBench's one-leg (the leg in its stand, the board's threaded socket): the
    /// repository's scene rewritten (`--repo`) or written into `--out`.
    #[command(name = "one-leg")]
    OneLeg {
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        repo: bool,
    },
    /// The coffee machine (the group head's bayonet, the ring that turns in it, the portafilter;
    /// a scene per machine pose): the repository's scenes rewritten (`--repo`) or written into
    /// `--out`.
    Coffee {
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        repo: bool,
    },
    /// The FMB single-object insertion (the tray, the plate with the fixture and the board's
    /// two holes; a scene per object): the repository's scenes rewritten (`--repo`) or written
    /// into `--out`.
    Fmb {
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        repo: bool,
    },
    /// The stickers (SIFT textures) the scenes put on the board and the cabinet, rewritten
    /// into `assets/textures` (or `--out`).
    Stickers {
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

/// Runs the subcommand.
pub fn run(args: Args) -> anyhow::Result<()> {
    match args {
        Args::Stickers { out } => report_stickers(out),
        Args::Locks { out, repo } => {
            let (dir, inc) = match (out, repo) {
                (None, true) => (paths::tasks_dir().join("door_locks"), Includes::repo()),
                (Some(out), false) => (out, Includes::absolute()?),
                _ => anyhow::bail!("give exactly one of --out and --repo"),
            };
            let files = lock_scenes(&inc);
            report(&write_files(&dir, &files)?)
        }
        Args::Latches { out, repo } => {
            let (dir, inc) = match (out, repo) {
                (None, true) => (paths::tasks_dir().join("latches"), Includes::repo()),
                (Some(out), false) => (out, Includes::absolute()?),
                _ => anyhow::bail!("give exactly one of --out and --repo"),
            };
            report(&write_files(&dir, &latch_scenes(&inc))?)
        }
        Args::OneLeg { out, repo } => {
            let (dir, inc) = match (out, repo) {
                (None, true) => (paths::tasks_dir().join("one_leg"), Includes::repo()),
                (Some(out), false) => (out, Includes::absolute()?),
                _ => anyhow::bail!("give exactly one of --out and --repo"),
            };
            report(&write_files(&dir, &one_leg_scenes(&inc))?)
        }
        Args::Coffee { out, repo } => {
            let (dir, inc) = match (out, repo) {
                (None, true) => (paths::tasks_dir().join("coffee_machine"), Includes::repo()),
                (Some(out), false) => (out, Includes::absolute()?),
                _ => anyhow::bail!("give exactly one of --out and --repo"),
            };
            report(&write_files(&dir, &coffee_scenes(&inc))?)
        }
        Args::Fmb { out, repo } => {
            let (dir, inc) = match (out, repo) {
                (None, true) => (paths::tasks_dir().join("fmb"), Includes::repo()),
                (Some(out), false) => (out, Includes::absolute()?),
                _ => anyhow::bail!("give exactly one of --out and --repo"),
            };
            report(&write_files(&dir, &fmb_scenes(&inc))?)
        }
        Args::Puzzle {
            out,
            repo,
            count,
            seed,
            gap1_deg,
            second_turn_deg,
            ledge1_depth_m,
            ledge_spacing_m,
        } => {
            let task_dir = paths::tasks_dir().join("insertion_puzzle");
            if repo {
                let files = PUZZLE_VARIANTS
                    .iter()
                    .map(|(n, p)| {
                        (
                            format!("scene_{n}.xml"),
                            puzzle_scene(n, p, &Includes::repo()),
                        )
                    })
                    .collect::<Vec<_>>();
                return report(&write_files(&task_dir, &files)?);
            }
            let out = out.ok_or_else(|| {
                anyhow::anyhow!("--out: give the task folder to write (or --repo)")
            })?;
            let span = |flag: &str, v: &str| -> anyhow::Result<Span> {
                parse_span(v).map_err(|e| anyhow::anyhow!("--{flag}: {e}"))
            };
            let family = PuzzleFamily {
                gap1_deg: span("gap1-deg", &gap1_deg)?,
                second_turn_deg: span("second-turn-deg", &second_turn_deg)?,
                ledge1_depth_m: span("ledge1-depth-m", &ledge1_depth_m)?,
                ledge_spacing_m: span("ledge-spacing-m", &ledge_spacing_m)?,
            };
            let (drawn, written) = write_puzzle_family(&out, &family, seed, count)?;
            for (n, p) in &drawn {
                println!(
                    "{n}: gaps at {:.0}° and {:.0}°, ledges {:.3} m and {:.3} m deep",
                    p.gap1_deg,
                    p.gap2_deg,
                    p.ledge1_depth_m,
                    p.last_ledge_m()
                );
            }
            report(&written)
        }
        Args::Drawer {
            out,
            repo,
            latch_deg,
        } => {
            let task_dir = paths::tasks_dir().join("drawer");
            if repo {
                return report(&write_files(&task_dir, &drawer_repo_files())?);
            }
            let out = out.ok_or_else(|| {
                anyhow::anyhow!("--out: give the task folder to write (or --repo)")
            })?;
            let (name, written) = write_drawer(&out, latch_deg)?;
            println!("{name}: unlatches at {latch_deg}° of handle travel");
            report(&written)
        }
    }
}

fn report_stickers(out: Option<PathBuf>) -> anyhow::Result<()> {
    let dir = out.unwrap_or_else(|| paths::assets_dir().join("textures"));
    report(&crate::tasks::stickers::write_stickers(&dir)?)
}

fn report(written: &[PathBuf]) -> anyhow::Result<()> {
    for p in written {
        eprintln!("wrote {}", p.display());
    }
    Ok(())
}
