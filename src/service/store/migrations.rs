//! The schema migrations of both stores, embedded in the binary at build time, as sqlx's
//! `migrate!` macro would embed them, without the macro crate (which builds a second SQLite).
//!
//! Each entry is what sqlx reads from a file `<version>_<description>.sql` of `migrations/`:
//! the version, the description with `_` as spaces and the SQL as written, so that the
//! checksums recorded in existing databases match. A test below checks the lists against the
//! directories, so that a migration file cannot be added without being listed.

use std::borrow::Cow;
use std::sync::LazyLock;

use sqlx::migrate::{Migration, MigrationType, Migrator};

/// (version, description, SQL), in version order.
type Embedded = (i64, &'static str, &'static str);

const SQLITE: &[Embedded] = &[
    (
        20261212000001,
        "initial",
        include_str!("../../../migrations/sqlite/20261212000001_initial.sql"),
    ),
    (
        20261214000001,
        "retry backoff",
        include_str!("../../../migrations/sqlite/20261214000001_retry_backoff.sql"),
    ),
    (
        20261214000002,
        "tenants",
        include_str!("../../../migrations/sqlite/20261214000002_tenants.sql"),
    ),
    (
        20261214000003,
        "job stage",
        include_str!("../../../migrations/sqlite/20261214000003_job_stage.sql"),
    ),
    (
        20261222000001,
        "job error fields",
        include_str!("../../../migrations/sqlite/20261222000001_job_error_fields.sql"),
    ),
    (
        20261223000001,
        "job result",
        include_str!("../../../migrations/sqlite/20261223000001_job_result.sql"),
    ),
];

const POSTGRES: &[Embedded] = &[
    (
        20261214000001,
        "initial",
        include_str!("../../../migrations/postgres/20261214000001_initial.sql"),
    ),
    (
        20261214000002,
        "tenants",
        include_str!("../../../migrations/postgres/20261214000002_tenants.sql"),
    ),
    (
        20261214000003,
        "job stage",
        include_str!("../../../migrations/postgres/20261214000003_job_stage.sql"),
    ),
    (
        20261222000001,
        "job error fields",
        include_str!("../../../migrations/postgres/20261222000001_job_error_fields.sql"),
    ),
    (
        20261223000001,
        "job result",
        include_str!("../../../migrations/postgres/20261223000001_job_result.sql"),
    ),
];

pub static SQLITE_MIGRATOR: LazyLock<Migrator> = LazyLock::new(|| migrator(SQLITE));
pub static POSTGRES_MIGRATOR: LazyLock<Migrator> = LazyLock::new(|| migrator(POSTGRES));

fn migrator(embedded: &'static [Embedded]) -> Migrator {
    let migrations = embedded
        .iter()
        .map(|&(version, description, sql)| {
            Migration::new(
                version,
                Cow::Borrowed(description),
                MigrationType::Simple,
                Cow::Borrowed(sql),
                false,
            )
        })
        .collect::<Vec<_>>();
    Migrator {
        migrations: Cow::Owned(migrations),
        ..Migrator::DEFAULT
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The files of `migrations/<dir>` as sqlx's directory source reads them.
    fn from_directory(dir: &str) -> Vec<(i64, String, String)> {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("migrations")
            .join(dir);
        let mut files: Vec<(i64, String, String)> = std::fs::read_dir(&path)
            .unwrap()
            .map(|entry| {
                let path = entry.unwrap().path();
                let name = path.file_name().unwrap().to_str().unwrap().to_string();
                let stem = name.strip_suffix(".sql").unwrap();
                let (version, description) = stem.split_once('_').unwrap();
                let sql = std::fs::read_to_string(&path).unwrap();
                (version.parse().unwrap(), description.replace('_', " "), sql)
            })
            .collect();
        files.sort();
        files
    }

    fn listed(embedded: &[Embedded]) -> Vec<(i64, String, String)> {
        embedded
            .iter()
            .map(|&(v, d, s)| (v, d.to_string(), s.to_string()))
            .collect()
    }

    #[test]
    fn every_migration_file_is_embedded_as_sqlx_would_read_it() {
        assert_eq!(listed(SQLITE), from_directory("sqlite"));
        assert_eq!(listed(POSTGRES), from_directory("postgres"));
        for migrator in [&*SQLITE_MIGRATOR, &*POSTGRES_MIGRATOR] {
            for m in migrator.iter() {
                assert!(!m.sql.trim_start().starts_with("-- no-transaction"));
            }
        }
    }
}
