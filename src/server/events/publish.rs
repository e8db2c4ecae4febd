//! The events of an observation request: one per applied observation, each with the
//! belief after it.

use crate::model::{self, Session};
use crate::server::store::SessionId;
use crate::wire::{self, Estimate, ObservationEvent, ObservationResponse};

use super::hub::{Hub, Kind};
use super::published::Published;

/// The belief after one observation, as its event shows it.
#[derive(Debug, Clone)]
pub(crate) struct StepView {
    belief: Vec<f64>,
    estimate: Estimate,
    entropy: f64,
    jsd_step: f64,
}

/// The belief after each observation of `batch`, applied one by one to `before`
/// (the session as it was before the batch): the same updates in the same order as
/// the batch's, so the last view is the batch's answer bit for bit. `None` if one
/// fails (it cannot, once the batch was applied).
pub(crate) fn replay(before: &Session, batch: &[model::Observation]) -> Option<Vec<StepView>> {
    let mut session = before.clone();
    batch
        .iter()
        .map(|o| {
            let outcome = session.observe(std::slice::from_ref(o)).ok()?;
            let belief = session.belief();
            Some(StepView {
                belief: belief.probs().to_vec(),
                estimate: Estimate::of(&session),
                entropy: belief.entropy(),
                jsd_step: outcome.jsd_step,
            })
        })
        .collect()
}

/// Publishes one `observation` event per observation of an applied request:
/// `observations` as received, `steps` the views of a batch ([`replay`]; `None`
/// for a single observation, whose view is `answer`, and for a batch nobody
/// watched when it began, whose events but the last are only counted). The
/// [`Published`] is the last event's (they are numbered in order).
pub(crate) fn observations(
    hub: &Hub,
    id: SessionId,
    observations: Vec<wire::Observation>,
    steps: Option<Vec<StepView>>,
    answer: &ObservationResponse,
) -> Published {
    let n = observations.len();
    let mut steps = steps.map(Vec::into_iter);
    let mut last = Published::done();
    for (i, o) in observations.into_iter().enumerate() {
        let view = match steps.as_mut() {
            Some(steps) => steps.next(),
            None if i + 1 == n => Some(StepView {
                belief: answer.belief.clone(),
                estimate: answer.estimate.clone(),
                entropy: answer.entropy,
                jsd_step: answer.jsd_step,
            }),
            None => None,
        };
        let Some(view) = view else {
            hub.unbuilt(id);
            continue;
        };
        let event = ObservationEvent {
            step: o.step,
            state: o.state,
            robot_action: o.robot_action,
            human_action: o.human_action,
            belief: view.belief,
            estimate: view.estimate,
            entropy: view.entropy,
            jsd_step: view.jsd_step,
        };
        last = hub.publish_json(id, Kind::Observation, &event);
    }
    last
}
