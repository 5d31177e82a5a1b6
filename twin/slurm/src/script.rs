//! The sbatch script of a job array: one task per shard, each line
//! explained in a comment, so users can keep it, edit it and submit it
//! themselves.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One argument of a task's command line.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Arg {
    /// A literal argument (quoted for the shell as needed).
    Text(String),
    /// The task's shard, `K/N`.
    Shard,
    /// The task's CPUs (`$SLURM_CPUS_PER_TASK`).
    Cpus,
}

impl Arg {
    /// A literal argument.
    pub fn text(s: impl Into<String>) -> Self {
        Self::Text(s.into())
    }

    /// A path argument.
    #[must_use]
    pub fn path(p: &Path) -> Self {
        Self::Text(p.display().to_string())
    }
}

/// Where and how an array's tasks run.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Resources {
    /// `--partition` (default: the cluster's default partition).
    pub partition: Option<String>,
    /// `--time`, the wall-clock limit of one task (default: the
    /// partition's).
    pub time: Option<String>,
    /// `--cpus-per-task` (at least 1).
    pub cpus_per_task: usize,
    /// More sbatch options, one `#SBATCH` line each (`--account=lab`,
    /// `--qos=short`, `--mem=2G`, ...).
    pub sbatch_args: Vec<String>,
}

/// A job array's sbatch script.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BatchScript {
    /// What the array does, one line (the script's first comment).
    pub title: String,
    /// `--job-name`.
    pub job_name: String,
    /// `N`: tasks `0..N`, one per shard.
    pub tasks: usize,
    /// The folder of the tasks' logs (`%x-%A_%a.log`).
    pub log_dir: PathBuf,
    /// `--chdir`: where tasks start.
    pub workdir: PathBuf,
    pub resources: Resources,
    /// The program a task runs (the twin binary) and its arguments.
    pub program: PathBuf,
    pub args: Vec<Arg>,
    /// What a task does and writes, for its comment (one or more lines).
    pub task_comment: String,
    /// The command that merges the tasks' outputs, shown in the header.
    pub merge_command: String,
    /// Where each task writes its twin's exit status (`exit-K`, written
    /// whole: a temporary file renamed), for jobs whose outcome is the exit
    /// status itself (a run: a failing script is an answer, not a lost
    /// task). `None`: the task becomes the twin (`exec`) and its outputs
    /// say how it went.
    pub status_dir: Option<PathBuf>,
}

/// `s` quoted for a POSIX shell where it needs it.
#[must_use]
pub fn shell_quote(s: &str) -> String {
    let plain = !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,+@%".contains(c));
    if plain {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

impl BatchScript {
    /// The file name the script is written to in its output folder.
    #[must_use]
    pub fn file_name(&self) -> String {
        format!("{}.sbatch", self.job_name)
    }

    /// The script's text; `path` is where it will be, for the
    /// resubmission examples of its header.
    #[must_use]
    pub fn render(&self, path: &Path) -> String {
        let last = self.tasks.saturating_sub(1);
        let path = shell_quote(&path.display().to_string());
        let r = &self.resources;
        let mut s = String::from("#!/bin/bash\n");
        let _ = write!(
            s,
            "# {title}\n\
             #\n\
             # A Slurm job array written by twin {version}: task K of the array (K = 0..{last},\n\
             # $SLURM_ARRAY_TASK_ID) runs one twin process, task K of {n}. `twin ... --slurm`\n\
             # submitted it with `sbatch --array`, followed it with squeue (and sacct where\n\
             # the cluster keeps accounting), resubmitted tasks that failed or were lost{and_merged}.\n\
             # You may keep this file, edit it and submit it yourself:\n\
             #     sbatch --array=0-{last} {path}    # every task\n\
             #     sbatch --array=3,5 {path}    # only tasks 3 and 5 (e.g. failed ones)\n\
             {merge}\
             # sbatch hands the submitting shell's environment to the tasks (SLURM_CONF,\n\
             # TWIN_PYTHON, ...). The paths below must be the same on the compute nodes (a\n\
             # shared file system).\n\
             #\n",
            title = self.title,
            version = env!("CARGO_PKG_VERSION"),
            n = self.tasks,
            and_merged = if self.merge_command.is_empty() {
                ""
            } else {
                ", and merged"
            },
            merge = if self.merge_command.is_empty() {
                String::new()
            } else {
                format!(
                    "# and once every task has written its output, merge:\n#     {}\n",
                    self.merge_command
                )
            },
        );
        s += "# The job's name, as squeue and sacct show it.\n";
        let _ = writeln!(s, "#SBATCH --job-name={}", self.job_name);
        s += "# Each task's stdout and stderr: %x is the job name, %A the array's job id,\n\
              # %a the task's index. The folder must exist before the job starts.\n";
        let _ = writeln!(
            s,
            "#SBATCH --output={}/%x-%A_%a.log",
            self.log_dir.display()
        );
        if let Some(p) = &r.partition {
            s += "# The partition (queue) the tasks run in.\n";
            let _ = writeln!(s, "#SBATCH --partition={p}");
        }
        if let Some(t) = &r.time {
            s += "# Wall-clock limit of one task (minutes, or [days-]hours:minutes:seconds); a\n\
                  # task past it ends as TIMEOUT (and is resubmitted, a bounded number of times).\n";
            let _ = writeln!(s, "#SBATCH --time={t}");
        }
        s += "# One process per task, with this many CPUs: its runs are spread over them.\n";
        s += "#SBATCH --ntasks=1\n";
        let _ = writeln!(s, "#SBATCH --cpus-per-task={}", r.cpus_per_task.max(1));
        s += "# Tasks start in the folder the twin was started from.\n";
        let _ = writeln!(s, "#SBATCH --chdir={}", self.workdir.display());
        if !r.sbatch_args.is_empty() {
            s += "# More sbatch options, as given (--sbatch-arg).\n";
            for a in &r.sbatch_args {
                let _ = writeln!(s, "#SBATCH {a}");
            }
        }
        s += "# (No --array line: the tasks to run are given on sbatch's command line.)\n\n";
        s += "# Stop at the first failing command; an unset variable is an error.\nset -eu\n";
        s += "# The twin binary (the nodes must see it at this path).\n";
        let _ = writeln!(
            s,
            "TWIN={}",
            shell_quote(&self.program.display().to_string())
        );
        s += "# This task's shard: K of N.\n";
        s += "K=${SLURM_ARRAY_TASK_ID:?submit this script with sbatch --array=...}\n";
        let _ = writeln!(s, "N={}", self.tasks);
        for line in self.task_comment.lines() {
            let _ = writeln!(s, "# {line}");
        }
        let mut command = String::from("\"$TWIN\"");
        for a in &self.args {
            command.push(' ');
            match a {
                Arg::Text(t) => command += &shell_quote(t),
                Arg::Shard => command += "\"$K/$N\"",
                Arg::Cpus => command += "\"${SLURM_CPUS_PER_TASK:-1}\"",
            }
        }
        match &self.status_dir {
            None => {
                let _ = writeln!(s, "exec {command}");
            }
            Some(dir) => {
                let dir = shell_quote(&dir.display().to_string());
                let _ = writeln!(s, "rc=0\n{command} || rc=$?");
                s += "# The twin's exit status is the task's answer (0: done; 2: bad input; 3: the\n\
                      # script failed; ...): written whole, so a half-written file is never read.\n";
                let _ = writeln!(
                    s,
                    "echo \"$rc\" > {dir}/exit-\"$K\".tmp\nmv -f {dir}/exit-\"$K\".tmp {dir}/exit-\"$K\"\nexit \"$rc\""
                );
            }
        }
        s
    }

    /// Where task `task` writes its exit status (with [`Self::status_dir`]).
    #[must_use]
    pub fn status_path(&self, task: usize) -> Option<PathBuf> {
        self.status_dir
            .as_ref()
            .map(|d| d.join(format!("exit-{task}")))
    }

    /// Writes the script into `dir` (and creates the log folder); returns
    /// its path.
    pub fn write(&self, dir: &Path) -> std::io::Result<PathBuf> {
        std::fs::create_dir_all(dir)?;
        std::fs::create_dir_all(&self.log_dir)?;
        let path = dir.join(self.file_name());
        std::fs::write(&path, self.render(&path))?;
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o755))?;
        }
        Ok(path)
    }

    /// The log file of task `task` of job `job` (Slurm's `%x-%A_%a.log`).
    #[must_use]
    pub fn log_path(&self, job: crate::JobId, task: usize) -> PathBuf {
        self.log_dir
            .join(format!("{}-{job}_{task}.log", self.job_name))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn script() -> BatchScript {
        BatchScript {
            title: "twin verify of demo.toml: 200 runs in 8 shards".into(),
            job_name: "twin-verify-demo".into(),
            tasks: 8,
            log_dir: "/data/out/slurm".into(),
            workdir: "/home/u".into(),
            resources: Resources {
                partition: Some("short".into()),
                time: Some("00:30:00".into()),
                cpus_per_task: 4,
                sbatch_args: vec!["--account=lab".into()],
            },
            program: "/opt/twin/bin/twin".into(),
            args: vec![
                Arg::text("verify"),
                Arg::text("/data/my scene.toml"),
                Arg::text("--shard"),
                Arg::Shard,
                Arg::text("--jobs"),
                Arg::Cpus,
            ],
            task_comment: "Shard K of N of the runs.".into(),
            merge_command: "twin verify merge /data/out --out /data/out".into(),
            status_dir: None,
        }
    }

    #[test]
    fn the_script_has_every_option_and_a_quoted_command() {
        let s = script().render(Path::new("/data/out/twin-verify-demo.sbatch"));
        assert!(s.starts_with("#!/bin/bash\n# twin verify of demo.toml"));
        for line in [
            "#SBATCH --job-name=twin-verify-demo",
            "#SBATCH --output=/data/out/slurm/%x-%A_%a.log",
            "#SBATCH --partition=short",
            "#SBATCH --time=00:30:00",
            "#SBATCH --cpus-per-task=4",
            "#SBATCH --chdir=/home/u",
            "#SBATCH --account=lab",
            "N=8",
            "exec \"$TWIN\" verify '/data/my scene.toml' --shard \"$K/$N\" --jobs \"${SLURM_CPUS_PER_TASK:-1}\"",
            "#     sbatch --array=0-7 /data/out/twin-verify-demo.sbatch    # every task",
        ] {
            assert!(s.lines().any(|l| l == line), "no line `{line}` in\n{s}");
        }
        // Every sbatch directive comes before the first command (sbatch
        // stops reading them there), and each has a comment above it.
        let lines: Vec<&str> = s.lines().collect();
        let first_command = lines
            .iter()
            .position(|l| !l.is_empty() && !l.starts_with('#'))
            .unwrap();
        for (i, l) in lines.iter().enumerate() {
            if l.starts_with("#SBATCH") {
                assert!(i < first_command);
                assert!(lines[i - 1].starts_with("# ") || lines[i - 1].starts_with("#SBATCH"));
            }
        }
    }

    #[test]
    fn shell_quoting() {
        assert_eq!(shell_quote("/a/b.toml"), "/a/b.toml");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), "'it'\\''s'");
        assert_eq!(shell_quote(""), "''");
    }
}
