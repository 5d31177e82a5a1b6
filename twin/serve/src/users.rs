//! Accounts and their API tokens.
//!
//! A token is `twin_<id>_<secret>`: the id (16 hex digits) finds the user,
//! the secret (64 hex digits, 256 random bits) is checked against its
//! Argon2id hash; the database never holds a token. A token checked once is
//! remembered in memory by its SHA-256 (with the hash it was checked
//! against, so a rotated token stops working at once), so requests after
//! the first cost a lookup, not an Argon2 run.

use std::collections::HashMap;
use std::sync::Mutex;

use argon2::Argon2;
use argon2::password_hash::{PasswordHasher, PasswordVerifier};
use rusqlite::{OptionalExtension, params};
use serde::Serialize;
use sha2::{Digest, Sha256};

use crate::clock::Clock;
use crate::db::Db;
use crate::error::ServeError;

/// What a user may do.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Submits experiments, sees and downloads their own.
    User,
    /// Sees the queue and every experiment, cancels any.
    Admin,
}

impl Role {
    fn name(self) -> &'static str {
        match self {
            Role::User => "user",
            Role::Admin => "admin",
        }
    }

    fn parse(s: &str) -> Role {
        if s == "admin" {
            Role::Admin
        } else {
            Role::User
        }
    }
}

/// A user as the service knows them.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct User {
    #[serde(skip)]
    pub id: i64,
    pub name: String,
    pub role: Role,
}

impl User {
    #[must_use]
    pub fn is_admin(&self) -> bool {
        self.role == Role::Admin
    }
}

/// A new token, shown once.
pub struct NewToken(pub String);

fn random_hex(bytes: usize) -> String {
    let mut buf = vec![0u8; bytes];
    getrandom::fill(&mut buf).expect("the OS has a random source");
    buf.iter().map(|b| format!("{b:02x}")).collect()
}

/// A random identifier of `bytes` bytes, as hex (experiment ids).
#[must_use]
pub fn random_id(bytes: usize) -> String {
    random_hex(bytes)
}

fn new_token() -> (String, String, String) {
    let id = random_hex(8);
    let secret = random_hex(32);
    let hash = Argon2::default()
        .hash_password(secret.as_bytes())
        .expect("hashing a 64-byte secret with a fresh salt")
        .to_string();
    (format!("twin_{id}_{secret}"), id, hash)
}

fn valid_name(name: &str) -> bool {
    (1..=64).contains(&name.len())
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

/// Creates a user and returns it with its token.
pub fn add(
    db: &Db,
    clock: &dyn Clock,
    name: &str,
    role: Role,
) -> Result<(User, NewToken), ServeError> {
    if !valid_name(name) {
        return Err(ServeError::BadUserName(name.to_string()));
    }
    let (token, token_id, hash) = new_token();
    let now = clock.now().0;
    let id = db.with(|c| {
        let exists: Option<i64> = c
            .query_row("SELECT id FROM users WHERE name = ?1", [name], |r| r.get(0))
            .optional()?;
        if exists.is_some() {
            return Ok(None);
        }
        c.execute(
            "INSERT INTO users (name, role, token_id, token_hash, created_ms) VALUES (?1, ?2, ?3, ?4, ?5)",
            params![name, role.name(), token_id, hash, now],
        )?;
        Ok(Some(c.last_insert_rowid()))
    })?;
    let id = id.ok_or_else(|| ServeError::UserExists(name.to_string()))?;
    Ok((
        User {
            id,
            name: name.to_string(),
            role,
        },
        NewToken(token),
    ))
}

/// Gives `name` a new token; the old one stops working.
pub fn rotate(db: &Db, name: &str) -> Result<NewToken, ServeError> {
    let (token, token_id, hash) = new_token();
    let n = db.with(|c| {
        c.execute(
            "UPDATE users SET token_id = ?1, token_hash = ?2 WHERE name = ?3",
            params![token_id, hash, name],
        )
    })?;
    if n == 0 {
        return Err(ServeError::NoSuchUser(name.to_string()));
    }
    Ok(NewToken(token))
}

/// Every user, by name.
pub fn list(db: &Db) -> Result<Vec<User>, ServeError> {
    db.with(|c| {
        let mut st = c.prepare("SELECT id, name, role FROM users ORDER BY name")?;
        let rows = st.query_map([], |r| {
            Ok(User {
                id: r.get(0)?,
                name: r.get(1)?,
                role: Role::parse(&r.get::<_, String>(2)?),
            })
        })?;
        rows.collect()
    })
}

/// Whether any user exists.
pub fn any(db: &Db) -> Result<bool, ServeError> {
    db.with(|c| c.query_row("SELECT EXISTS (SELECT 1 FROM users)", [], |r| r.get(0)))
}

/// Checks tokens, remembering those that passed.
#[derive(Default)]
pub struct Authenticator {
    /// SHA-256 of a token -> the user's id and the hash it was checked against.
    checked: Mutex<HashMap<[u8; 32], (i64, String)>>,
}

/// Entries kept before the memory of checked tokens starts afresh.
const MAX_REMEMBERED: usize = 10_000;

impl Authenticator {
    /// The user `token` belongs to, or `None` (blocking: it may run Argon2).
    pub fn authenticate(&self, db: &Db, token: &str) -> Result<Option<User>, ServeError> {
        let Some((token_id, secret)) = token
            .strip_prefix("twin_")
            .and_then(|rest| rest.split_once('_'))
        else {
            return Ok(None);
        };
        let digest: [u8; 32] = Sha256::digest(token.as_bytes()).into();
        let row = db.with(|c| {
            c.query_row(
                "SELECT id, name, role, token_hash FROM users WHERE token_id = ?1",
                [token_id],
                |r| {
                    Ok((
                        User {
                            id: r.get(0)?,
                            name: r.get(1)?,
                            role: Role::parse(&r.get::<_, String>(2)?),
                        },
                        r.get::<_, String>(3)?,
                    ))
                },
            )
            .optional()
        })?;
        let Some((user, hash)) = row else {
            return Ok(None);
        };
        let mut checked = self.checked.lock().unwrap_or_else(|p| p.into_inner());
        if checked
            .get(&digest)
            .is_some_and(|(id, h)| *id == user.id && *h == hash)
        {
            return Ok(Some(user));
        }
        drop(checked);
        if Argon2::default()
            .verify_password(secret.as_bytes(), hash.as_str())
            .is_err()
        {
            return Ok(None);
        }
        checked = self.checked.lock().unwrap_or_else(|p| p.into_inner());
        if checked.len() >= MAX_REMEMBERED {
            checked.clear();
        }
        checked.insert(digest, (user.id, hash));
        Ok(Some(user))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::SystemClock;

    fn db(name: &str) -> Db {
        let d =
            std::env::temp_dir().join(format!("twin-serve-users-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        Db::open(&d).unwrap()
    }

    #[test]
    fn tokens_authenticate_their_user_only() {
        let db = db("auth");
        let (alice, NewToken(ta)) = add(&db, &SystemClock, "alice", Role::User).unwrap();
        let (_, NewToken(tb)) = add(&db, &SystemClock, "bob", Role::Admin).unwrap();
        let auth = Authenticator::default();
        assert_eq!(auth.authenticate(&db, &ta).unwrap(), Some(alice.clone()));
        // Remembered: the same answer without Argon2.
        assert_eq!(auth.authenticate(&db, &ta).unwrap(), Some(alice));
        assert!(auth.authenticate(&db, &tb).unwrap().unwrap().is_admin());
        // Alice's id with another secret, garbage, nothing.
        let forged = format!(
            "{}{}",
            &ta[..ta.len() - 1],
            if ta.ends_with('0') { '1' } else { '0' }
        );
        assert_eq!(auth.authenticate(&db, &forged).unwrap(), None);
        assert_eq!(auth.authenticate(&db, "twin_x").unwrap(), None);
        assert_eq!(auth.authenticate(&db, "").unwrap(), None);
        // The database holds no token.
        let stored: String = db
            .with(|c| {
                c.query_row(
                    "SELECT token_hash FROM users WHERE name = 'alice'",
                    [],
                    |r| r.get(0),
                )
            })
            .unwrap();
        assert!(stored.starts_with("$argon2id$") && !stored.contains(&ta[22..]));
    }

    #[test]
    fn a_rotated_token_stops_working_at_once() {
        let db = db("rotate");
        let (_, NewToken(old)) = add(&db, &SystemClock, "carol", Role::User).unwrap();
        let auth = Authenticator::default();
        assert!(auth.authenticate(&db, &old).unwrap().is_some());
        let NewToken(new) = rotate(&db, "carol").unwrap();
        assert_eq!(auth.authenticate(&db, &old).unwrap(), None);
        assert!(auth.authenticate(&db, &new).unwrap().is_some());
    }

    #[test]
    fn names_are_checked_and_unique() {
        let db = db("names");
        assert!(matches!(
            add(&db, &SystemClock, "../x", Role::User),
            Err(ServeError::BadUserName(_))
        ));
        add(&db, &SystemClock, "dave", Role::User).unwrap();
        assert!(matches!(
            add(&db, &SystemClock, "dave", Role::User),
            Err(ServeError::UserExists(_))
        ));
        assert!(matches!(
            rotate(&db, "erin"),
            Err(ServeError::NoSuchUser(_))
        ));
    }
}
