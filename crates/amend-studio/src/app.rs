//! The server's state: the protocol, the scenes, the database and the live sessions.

use std::collections::HashMap;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};

use tokio::sync::Mutex as AsyncMutex;

use crate::error::{Result, StudioError};
use crate::protocol::Protocol;
use crate::session::Session;
use crate::store::Store;
use crate::world::SceneWorld;
use amend_study::resolve_scene;

/// How to start the studio.
#[derive(Debug, Clone)]
pub struct StudioConfig {
    /// The study protocol.
    pub protocol: Protocol,
    /// Where scene files named by the protocol are looked up (the protocol file's folder).
    pub protocol_dir: Option<PathBuf>,
    /// The exploration scene: a built-in name or a scene file (default: study-wide).
    pub explore_scene: Option<String>,
    /// The database file.
    pub db: PathBuf,
}

/// A live session, locked while one request works on it.
pub type SharedSession = Arc<AsyncMutex<Session>>;

/// Everything the handlers share.
pub struct App {
    /// The protocol new sessions follow.
    pub protocol: Arc<Protocol>,
    /// The exploration scene.
    pub explore_world: Arc<SceneWorld>,
    /// The protocol's scenes, in order.
    pub study_worlds: Vec<Arc<SceneWorld>>,
    /// The practice round's scene, if the protocol has a practice round.
    pub practice_world: Option<Arc<SceneWorld>>,
    /// The database.
    pub store: Arc<Mutex<Store>>,
    sessions: AsyncMutex<HashMap<String, SharedSession>>,
    /// Scenes of resumed sessions, by (TOML, waypoints).
    worlds: Mutex<HashMap<(String, usize), Arc<SceneWorld>>>,
    /// Protocols of resumed sessions, by their TOML.
    protocols: Mutex<HashMap<String, Arc<Protocol>>>,
}

impl std::fmt::Debug for App {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("App")
            .field("protocol", &self.protocol.name)
            .finish_non_exhaustive()
    }
}

impl App {
    /// Loads the scenes (planning each one's goal) and opens the database.
    pub fn new(config: StudioConfig) -> Result<Self> {
        let protocol = Arc::new(config.protocol);
        let dir = config.protocol_dir.as_deref();
        let n = protocol.waypoints;
        let mut worlds = HashMap::new();
        let mut load = |(name, toml): (String, String)| -> Result<Arc<SceneWorld>> {
            let key = (toml.clone(), n);
            if let Some(w) = worlds.get(&key) {
                return Ok(Arc::clone(w));
            }
            let world = Arc::new(SceneWorld::load(&name, &toml, n)?);
            worlds.insert(key, Arc::clone(&world));
            Ok(world)
        };
        let study_worlds = protocol
            .scenes
            .iter()
            .map(|s| {
                resolve_scene(s, dir)
                    .map_err(StudioError::from)
                    .and_then(&mut load)
            })
            .collect::<Result<Vec<_>>>()?;
        let practice_world = protocol
            .practice
            .as_ref()
            .map(|p| {
                resolve_scene(&p.scene, dir)
                    .map_err(StudioError::from)
                    .and_then(&mut load)
            })
            .transpose()?;
        let explore = config.explore_scene.as_deref().unwrap_or("study-wide");
        let explore_world = load(resolve_scene(explore, None)?)?;
        let store = Store::open(&config.db)?;
        let mut protocols = HashMap::new();
        protocols.insert(protocol.source.clone(), Arc::clone(&protocol));
        Ok(App {
            protocol,
            explore_world,
            study_worlds,
            practice_world,
            store: Arc::new(Mutex::new(store)),
            sessions: AsyncMutex::new(HashMap::new()),
            worlds: Mutex::new(worlds),
            protocols: Mutex::new(protocols),
        })
    }

    /// Keeps a new session live.
    pub async fn insert(&self, session: Session) -> SharedSession {
        let token = session.token().to_string();
        let shared = Arc::new(AsyncMutex::new(session));
        self.sessions
            .lock()
            .await
            .insert(token, Arc::clone(&shared));
        shared
    }

    /// The live session with `token`, resumed from the database if the server has not seen it
    /// since it started.
    pub async fn session(self: &Arc<Self>, token: &str) -> Result<SharedSession> {
        if let Some(s) = self.sessions.lock().await.get(token) {
            return Ok(Arc::clone(s));
        }
        let app = Arc::clone(self);
        let owned = token.to_string();
        let session = blocking(move || app.resume(&owned)).await?;
        let mut sessions = self.sessions.lock().await;
        // Another request may have resumed it meanwhile: keep the first.
        let entry = sessions
            .entry(token.to_string())
            .or_insert_with(|| Arc::new(AsyncMutex::new(session)));
        Ok(Arc::clone(entry))
    }

    fn resume(&self, token: &str) -> Result<Session> {
        let stored = crate::session::with_store(&self.store, |s| s.load_session(token))?
            .ok_or_else(|| StudioError::NotFound(format!("no session '{token}'")))?;
        let protocol = {
            let mut cache = self.protocols.lock().unwrap_or_else(|p| p.into_inner());
            match cache.get(&stored.protocol_toml) {
                Some(p) => Arc::clone(p),
                None => {
                    let p = Arc::new(Protocol::from_toml_str(
                        &stored.protocol_toml,
                        &format!("stored with session {token}"),
                    )?);
                    cache.insert(stored.protocol_toml.clone(), Arc::clone(&p));
                    p
                }
            }
        };
        // Every block is on the session's scene but the practice round, on its own.
        let worlds = stored
            .blocks
            .iter()
            .map(|b| {
                let (name, toml) = b.practice.as_ref().unwrap_or(&stored.scene);
                self.world(name, toml, stored.waypoints)
            })
            .collect::<Result<Vec<_>>>()?;
        Session::resume(stored, protocol, worlds, &self.store)
    }

    /// The scene with `toml` at `waypoints` waypoints, loaded once.
    fn world(&self, name: &str, toml: &str, waypoints: usize) -> Result<Arc<SceneWorld>> {
        let key = (toml.to_string(), waypoints);
        let cached = self
            .worlds
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .get(&key)
            .cloned();
        if let Some(w) = cached {
            return Ok(w);
        }
        let w = Arc::new(SceneWorld::load(name, toml, waypoints)?);
        self.worlds
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .insert(key, Arc::clone(&w));
        Ok(w)
    }
}

/// Runs CPU or database work off the async threads; a panic in it becomes a 500.
pub async fn blocking<R: Send + 'static>(
    work: impl FnOnce() -> Result<R> + Send + 'static,
) -> Result<R> {
    tokio::task::spawn_blocking(work).await?
}
