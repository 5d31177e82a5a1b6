//! `twin serve`: the remotely accessible testbed (crate `twin-serve`), and
//! its users (`twin serve user add NAME [--admin]`).

use std::path::PathBuf;

use clap::{Args, Subcommand};
use twin_serve::clock::SystemClock;
use twin_serve::users::{self, NewToken, Role};
use twin_serve::{Config, Overrides};

use crate::Failure;

#[derive(Args)]
pub struct ServeArgs {
    /// The service's settings (TOML, every key optional; see the README).
    #[arg(long, global = true, value_name = "FILE")]
    config: Option<PathBuf>,
    /// The data folder: database, uploads, results (overrides `data_dir`).
    #[arg(long, global = true, value_name = "DIR")]
    data: Option<PathBuf>,
    /// Listen on ADDR:PORT (overrides `listen`; port 0 picks a free one).
    #[arg(long, value_name = "ADDR")]
    listen: Option<String>,
    /// Experiments that run at once (overrides `workers`).
    #[arg(long, value_name = "N")]
    workers: Option<usize>,
    #[command(subcommand)]
    command: Option<ServeCommand>,
}

#[derive(Subcommand)]
enum ServeCommand {
    /// Manage the service's users (works while it runs).
    #[command(subcommand)]
    User(UserCommand),
}

#[derive(Subcommand)]
enum UserCommand {
    /// Create a user and print their API token (shown only now).
    Add {
        name: String,
        /// An admin sees the queue and every experiment and can cancel any.
        #[arg(long)]
        admin: bool,
    },
    /// List the users.
    List,
    /// Give a user a new token (the old one stops working) and print it.
    Token { name: String },
}

pub fn serve(args: &ServeArgs) -> Result<(), Failure> {
    let overrides = Overrides {
        listen: args.listen.clone(),
        data_dir: args.data.clone(),
        workers: args.workers,
    };
    let config = Config::load(args.config.as_deref(), &overrides).map_err(Failure::input)?;
    match &args.command {
        None => twin_serve::run(config).map_err(Failure::run),
        Some(ServeCommand::User(cmd)) => user(&config, cmd),
    }
}

fn user(config: &Config, cmd: &UserCommand) -> Result<(), Failure> {
    let db = twin_serve::db::Db::open(&config.data_dir).map_err(Failure::run)?;
    match cmd {
        UserCommand::Add { name, admin } => {
            let role = if *admin { Role::Admin } else { Role::User };
            let (u, NewToken(token)) =
                users::add(&db, &SystemClock, name, role).map_err(Failure::input)?;
            println!(
                "created {} ({:?}); its token, shown only now:\n  {token}",
                u.name, u.role
            );
        }
        UserCommand::List => {
            for u in users::list(&db).map_err(Failure::run)? {
                println!("{}\t{:?}", u.name, u.role);
            }
        }
        UserCommand::Token { name } => {
            let NewToken(token) = users::rotate(&db, name).map_err(Failure::input)?;
            println!("new token of {name} (the old one no longer works):\n  {token}");
        }
    }
    Ok(())
}
