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
/// watched when it began, whose events but the last are only counted,
/// [`Hub::unbuilt`]). The [`Published`] is the last event's (they are numbered in
/// order).
pub(crate) async fn observations(
    hub: &Hub,
    id: SessionId,
    mut observations: Vec<wire::Observation>,
    steps: Option<Vec<StepView>>,
    answer: &ObservationResponse,
) -> Published {
    let Some(steps) = steps else {
        let Some(o) = observations.pop() else {
            return Published::done();
        };
        // Queued ahead of the last event: waiting for that one waits for both.
        let _ = hub.unbuilt(id, observations.len() as u64);
        let view = || StepView {
            belief: answer.belief.clone(),
            estimate: answer.estimate.clone(),
            entropy: answer.entropy,
            jsd_step: answer.jsd_step,
        };
        return hub
            .publish_with(id, Kind::Observation, || event(o, view()))
            .await;
    };
    let mut last = Published::done();
    for (o, view) in observations.into_iter().zip(steps) {
        last = hub.publish_json(id, Kind::Observation, &event(o, view));
    }
    last
}

/// The event of observation `o`, with the view of the belief after it.
fn event(o: wire::Observation, view: StepView) -> ObservationEvent {
    ObservationEvent {
        step: o.step,
        state: o.state,
        robot_action: o.robot_action,
        human_action: o.human_action,
        belief: view.belief,
        estimate: view.estimate,
        entropy: view.entropy,
        jsd_step: view.jsd_step,
    }
}
