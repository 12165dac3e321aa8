//! The bridge's loop: joint states in as they come, a command every control period, a
//! learning step on a worker thread (the arm holds meanwhile), the master watched.

use std::future::Future;
use std::time::{Duration, SystemTime, UNIX_EPOCH};

use tokio::sync::mpsc;
use tokio::time::MissedTickBehavior;

use crate::bridge::{Bridge, Event, Output};
use crate::config::BridgeConfig;
use crate::error::{BridgeError, Result};
use crate::safety::{Refusal, read_joint_state};
use crate::teacher::{Learned, Teacher};
use crate::transport::{Health, Incoming, Transport};

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub struct Summary {
    /// Corrections learned from.
    pub corrections: usize,
    /// The final weights.
    pub weights: Vec<f64>,
    /// The database session's id, if recording.
    pub session: Option<i64>,
}

/// Wall time, seconds since the epoch (what ROS stamps carry).
fn clock() -> f64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map(|d| d.as_secs_f64())
        .unwrap_or(0.0)
}

/// Zero velocity commands sent on a clean stop.
const STOP_COMMANDS: usize = 10;

type LessonJob = tokio::task::JoinHandle<(Teacher, std::result::Result<Learned, String>)>;

/// Runs the bridge over transport `T` until `shutdown` completes or every run is done;
/// `on_event` sees everything it does.
pub async fn run<T: Transport>(
    config: BridgeConfig,
    shutdown: impl Future<Output = ()>,
    mut on_event: impl FnMut(&Event),
) -> Result<Summary> {
    let setup = config.clone();
    let teacher = tokio::task::spawn_blocking(move || Teacher::new(&setup))
        .await
        .map_err(|e| BridgeError::Setup(format!("the set-up panicked: {e}")))??;
    on_event(&Event::Ready {
        features: teacher.feature_names().to_vec(),
        norm: teacher.norm().to_string(),
        session: teacher.session(),
    });
    let mut bridge = Bridge::new(config.clone(), teacher);
    let (tx, mut rx) = mpsc::channel(256);
    tokio::pin!(shutdown);

    let master = config.master_uri();
    let mut link: Option<T> = None;
    let mut waiting_said = false;
    while link.is_none() {
        match T::connect(&config, tx.clone()).await {
            Ok(l) => link = Some(l),
            Err(e) => {
                if !waiting_said {
                    on_event(&Event::WaitingForMaster {
                        master: master.clone(),
                        reason: e.to_string(),
                    });
                    waiting_said = true;
                }
                tokio::select! {
                    _ = &mut shutdown => return finish(bridge, None::<&T>, &mut on_event).await,
                    _ = tokio::time::sleep(Duration::from_secs(1)) => {}
                }
            }
        }
    }
    on_event(&Event::Connected {
        master: master.clone(),
    });

    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / config.control.rate));
    ticker.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut check = tokio::time::interval(Duration::from_secs_f64(config.ros.master_check));
    check.set_missed_tick_behavior(MissedTickBehavior::Skip);
    let mut lesson: Option<LessonJob> = None;
    let mut master_lost = false;
    let mut send_failed = f64::NEG_INFINITY;
    let names = config.arm.joint_names.clone();
    let max_age = config.safety.max_age;

    loop {
        tokio::select! {
            _ = &mut shutdown => break,
            Some(message) = rx.recv() => {
                let now = clock();
                match message {
                    Incoming::JointState(m) => {
                        bridge.on_joint_state(now, read_joint_state(&m, &names, now, max_age))
                    }
                    Incoming::Torques(t) => bridge.on_torques(t),
                    Incoming::Unreadable(reason) => bridge.on_joint_state(
                        now,
                        Err(Refusal { kind: "unreadable", reason }),
                    ),
                }
            }
            _ = ticker.tick() => {
                let now = clock();
                if let (Some(v), Some(l)) = (bridge.tick(now), &link)
                    && let Err(e) = l.send_velocity(&v).await
                    && now - send_failed > 1.0
                {
                    send_failed = now;
                    on_event(&Event::SendFailed { reason: e.to_string() });
                }
                if lesson.is_none()
                    && let Some(l) = bridge.take_lesson()
                {
                    lesson = Some(tokio::task::spawn_blocking(move || {
                        let mut teacher = l.teacher;
                        let outcome = teacher.correct(l.waypoint, l.q).map_err(|e| e.to_string());
                        (teacher, outcome)
                    }));
                }
            }
            done = async { lesson.as_mut().expect("guarded").await }, if lesson.is_some() => {
                lesson = None;
                let (teacher, outcome) = done
                    .map_err(|e| BridgeError::Setup(format!("the learning step panicked: {e}")))?;
                bridge.learned(clock(), teacher, outcome);
            }
            _ = check.tick() => {
                let health = match &link {
                    Some(l) => tokio::time::timeout(Duration::from_millis(500), l.health())
                        .await
                        .unwrap_or(Health::MasterUnreachable),
                    None => Health::Forgotten,
                };
                match health {
                    Health::Ok if master_lost => {
                        master_lost = false;
                        on_event(&Event::MasterBack { reregistered: false });
                    }
                    Health::Ok => {}
                    Health::MasterUnreachable => {
                        if !master_lost {
                            master_lost = true;
                            on_event(&Event::MasterLost);
                        }
                    }
                    Health::Forgotten => {
                        // The master restarted: register anew (the old node goes first, its
                        // name is the new one's).
                        link = None;
                        match T::connect(&config, tx.clone()).await {
                            Ok(l) => {
                                link = Some(l);
                                master_lost = false;
                                bridge.republish();
                                on_event(&Event::MasterBack { reregistered: true });
                            }
                            Err(_) => {
                                if !master_lost {
                                    master_lost = true;
                                    on_event(&Event::MasterLost);
                                }
                            }
                        }
                    }
                }
            }
        }
        if let Some(l) = &link {
            let robot = bridge.robot().cloned();
            for output in bridge.drain_outputs() {
                if let Some(robot) = &robot
                    && let Err(e) = l.publish(&output, robot).await
                {
                    on_event(&Event::SendFailed {
                        reason: e.to_string(),
                    });
                }
            }
        }
        for event in bridge.drain_events() {
            on_event(&event);
        }
        if bridge.finished() {
            break;
        }
    }
    if let Some(job) = lesson.take()
        && let Ok((teacher, outcome)) = job.await
    {
        bridge.learned(clock(), teacher, outcome);
        for event in bridge.drain_events() {
            on_event(&event);
        }
    }
    finish(bridge, link.as_ref(), &mut on_event).await
}

/// A clean stop: the arm told to hold still, the session closed.
async fn finish<T: Transport>(
    mut bridge: Bridge,
    link: Option<&T>,
    on_event: &mut impl FnMut(&Event),
) -> Result<Summary> {
    let commanded = link.is_some() && bridge.has_commanded();
    if let Some(l) = link
        && commanded
    {
        if let Some(robot) = bridge.robot().cloned() {
            let _ = l.publish(&Output::Hold, &robot).await;
        }
        let dof = bridge.robot().map_or(0, |r| r.dof());
        for _ in 0..STOP_COMMANDS {
            let _ = l.send_velocity(&vec![0.0; dof]).await;
            tokio::time::sleep(Duration::from_millis(10)).await;
        }
    }
    let teacher = bridge
        .teacher_mut()
        .ok_or_else(|| BridgeError::Setup("the learning state was lost".into()))?;
    teacher.finish()?;
    let summary = Summary {
        corrections: teacher.corrections(),
        weights: teacher.weights().to_vec(),
        session: teacher.session(),
    };
    on_event(&Event::Stopped {
        corrections: summary.corrections,
        commanded,
    });
    Ok(summary)
}
