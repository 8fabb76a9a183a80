//! The Zenoh key expressions of a run: every key starts with `fleet/<run-id>/`, so two runs
//! never see each other's samples (run ids and group names are valid key chunks: letters,
//! digits, `-` and `_`).
//!
//! | key | who puts or answers | what |
//! |---|---|---|
//! | `fleet/R/join/<g>` | bridge (queryable) | a join's hello, answered with the welcome or an error |
//! | `fleet/R/g/<g>/state` | bridge → join | every state sample (a frame) |
//! | `fleet/R/g/<g>/commands` | join → bridge | the group's command samples (frames) |
//! | `fleet/R/g/<g>/order` | bridge → join | start an epoch, kill one, stop (JSON) |
//! | `fleet/R/g/<g>/report` | join → bridge | its controller exited (JSON) |
//! | `fleet/R/g/<g>/alive` | join (liveliness token) | the bridge sees a join come and go |
//! | `fleet/R/bridge/alive` | bridge (liveliness token) | a join sees the bridge come and go |

/// The keys of run `run`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    run: String,
}

/// Whether `chunk` may be one chunk of a key: 1 or more of `A-Z a-z 0-9 - _` (no `*`, `$`,
/// `#`, `?`, `/`).
pub fn is_key_chunk(chunk: &str) -> bool {
    !chunk.is_empty()
        && chunk
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'-' || b == b'_')
}

impl Keys {
    /// `None` when `run` is not a valid key chunk.
    pub fn new(run: &str) -> Option<Self> {
        is_key_chunk(run).then(|| Self {
            run: run.to_owned(),
        })
    }

    pub fn run(&self) -> &str {
        &self.run
    }

    fn group(&self, group: &str, leaf: &str) -> String {
        format!("fleet/{}/g/{group}/{leaf}", self.run)
    }

    pub fn join(&self, group: &str) -> String {
        format!("fleet/{}/join/{group}", self.run)
    }

    /// Every group's join key (the bridge's queryable).
    pub fn join_any(&self) -> String {
        self.join("*")
    }

    /// The group named by a join key of this run (`None` for any other key).
    pub fn group_of_join(&self, key: &str) -> Option<String> {
        let prefix = format!("fleet/{}/join/", self.run);
        key.strip_prefix(&prefix)
            .filter(|g| is_key_chunk(g))
            .map(str::to_owned)
    }

    pub fn state(&self, group: &str) -> String {
        self.group(group, "state")
    }

    pub fn commands(&self, group: &str) -> String {
        self.group(group, "commands")
    }

    pub fn order(&self, group: &str) -> String {
        self.group(group, "order")
    }

    pub fn report(&self, group: &str) -> String {
        self.group(group, "report")
    }

    pub fn alive(&self, group: &str) -> String {
        self.group(group, "alive")
    }

    /// Every group's liveliness key (the bridge's liveliness subscriber).
    pub fn alive_any(&self) -> String {
        self.alive("*")
    }

    /// The group named by an alive key of this run.
    pub fn group_of_alive(&self, key: &str) -> Option<String> {
        let prefix = format!("fleet/{}/g/", self.run);
        key.strip_prefix(&prefix)?
            .strip_suffix("/alive")
            .filter(|g| is_key_chunk(g))
            .map(str::to_owned)
    }

    pub fn bridge_alive(&self) -> String {
        format!("fleet/{}/bridge/alive", self.run)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_carry_the_run_id_and_the_group() {
        let k = Keys::new("20261215-133500-ab12").unwrap();
        assert_eq!(k.state("far"), "fleet/20261215-133500-ab12/g/far/state");
        assert_eq!(
            k.commands("far"),
            "fleet/20261215-133500-ab12/g/far/commands"
        );
        assert_eq!(k.join("far"), "fleet/20261215-133500-ab12/join/far");
        assert_eq!(k.join_any(), "fleet/20261215-133500-ab12/join/*");
        assert_eq!(k.alive_any(), "fleet/20261215-133500-ab12/g/*/alive");
        assert_eq!(k.bridge_alive(), "fleet/20261215-133500-ab12/bridge/alive");
        assert_eq!(k.group_of_join(&k.join("far")).as_deref(), Some("far"));
        assert_eq!(
            k.group_of_alive(&k.alive("a-b_2")).as_deref(),
            Some("a-b_2")
        );
        assert_eq!(k.group_of_join("fleet/other/join/far"), None);
        assert_eq!(
            k.group_of_alive("fleet/20261215-133500-ab12/g/x/y/alive"),
            None
        );
        for key in [
            k.state("far"),
            k.order("far"),
            k.report("far"),
            k.join_any(),
        ] {
            zenoh::key_expr::KeyExpr::try_from(key.clone()).expect(&key);
        }
    }

    #[test]
    fn a_run_id_that_is_not_a_key_chunk_is_refused() {
        for bad in ["", "a/b", "a*", "$x", "a b"] {
            assert!(Keys::new(bad).is_none(), "{bad:?}");
        }
    }
}
