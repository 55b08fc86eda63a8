//! Unit and property tests of the wire conversions: every domain value survives the round trip,
//! and every malformed payload is refused with the error that names it.

use super::*;
use crate::body::BodyError;
use proptest::prelude::*;

fn plan_strategy() -> impl Strategy<Value = BodyPlan> {
    prop_oneof![Just(BodyPlan::Six), Just(BodyPlan::Eight)]
}

fn words(
    plan: BodyPlan,
    len: impl Into<prop::collection::SizeRange>,
) -> impl Strategy<Value = Vec<Activation>> {
    prop::collection::vec(any::<u16>(), len).prop_map(move |raw| {
        raw.into_iter()
            .map(|w| Activation(w & plan.activation_mask()))
            .collect()
    })
}

fn genes(
    plan: BodyPlan,
    len: impl Into<prop::collection::SizeRange>,
) -> impl Strategy<Value = Vec<GeneRecord>> {
    prop::collection::vec((any::<u16>(), any::<u8>()), len).prop_map(move |raw| {
        raw.into_iter()
            .map(|(w, repetitions)| GeneRecord {
                activation: Activation(w & plan.activation_mask()),
                repetitions,
            })
            .collect()
    })
}

fn published_strategy() -> impl Strategy<Value = PublishedGait> {
    plan_strategy().prop_flat_map(|plan| {
        (
            (any::<u64>(), any::<u64>(), -1.0e6..1.0e6f64, any::<u64>()),
            // Mostly short sections, sometimes the longest the payload holds.
            prop_oneof![4 => words(plan, 0..40), 1 => words(plan, MAX_SECTION_LEN)],
            prop_oneof![4 => words(plan, 1..40), 1 => words(plan, MAX_SECTION_LEN)],
            (
                prop_oneof![Just(ChromosomeKind::Fixed), Just(ChromosomeKind::Variable)],
                any::<u32>(),
                any::<u32>(),
                genes(plan, 0..20),
                genes(plan, 0..20),
            ),
            any::<bool>(),
        )
            .prop_map(
                move |(
                    (model_version, generation, fitness, published_unix_ns),
                    start,
                    iterative,
                    (kind, coordinators, inhibitors, start_genes, iterative_genes),
                    solver,
                )| PublishedGait {
                    model_version,
                    generation,
                    fitness,
                    gait: Gait::new(plan, start, iterative).unwrap(),
                    chromosome: ChromosomeRecord {
                        kind,
                        coordinators,
                        inhibitors,
                        start: start_genes,
                        iterative: iterative_genes,
                    },
                    published_unix_ns,
                    source: if solver {
                        GaitSource::Solver
                    } else {
                        GaitSource::Cga
                    },
                },
            )
    })
}

fn optimum_strategy() -> impl Strategy<Value = (GaitSource, OptimumStatus)> {
    (
        prop_oneof![Just(GaitSource::Cga), Just(GaitSource::Solver)],
        prop_oneof![
            Just(OptimumState::Off),
            Just(OptimumState::Solving),
            Just(OptimumState::Exact),
            Just(OptimumState::Bound),
        ],
        any::<u64>(),
        (-1e9..1e9f64, -1e9..1e9f64, -1e9..1e9f64),
        (any::<bool>(), any::<bool>(), any::<u64>()),
    )
        .prop_map(
            |(
                source,
                state,
                model_version,
                (horizon_fitness, long_run_fitness, gap),
                (certified_optimal, learner_idle, solve_ms),
            )| {
                (
                    source,
                    OptimumStatus {
                        state,
                        model_version,
                        horizon_fitness,
                        long_run_fitness,
                        gap,
                        certified_optimal,
                        learner_idle,
                        solve_ms,
                    },
                )
            },
        )
}

fn driver_state_strategy() -> impl Strategy<Value = DriverState> {
    prop_oneof![
        Just(DriverState::Starting),
        Just(DriverState::Connected),
        Just(DriverState::Reconnecting),
        Just(DriverState::Stopped),
    ]
}

fn status_strategy() -> impl Strategy<Value = DaemonStatus> {
    (
        (
            any::<u64>(),
            -1e9..1e9f64,
            -1e9..1e9f64,
            -1e9..1e9f64,
            any::<u64>(),
        ),
        (any::<u64>(), -1e9..1e9f64, any::<u64>(), any::<u64>()),
        (
            prop::array::uniform6(any::<u64>()),
            prop::array::uniform3(any::<u32>()),
            driver_state_strategy(),
        ),
        "[a-zé:/0-9]{0,21}",
        (any::<bool>(), any::<u64>(), any::<u64>()),
        optimum_strategy(),
    )
        .prop_map(
            |(
                (generation, generations_per_second, best_fitness, mean_fitness, model_version),
                (active_gait_generation, active_gait_fitness, active_gait_model_version, uptime_ms),
                (counters, lateness, driver_state),
                driver,
                (failing, failures, last_checkpoint_unix_ns),
                (active_gait_source, optimum),
            )| DaemonStatus {
                generation,
                generations_per_second,
                best_fitness,
                mean_fitness,
                model_version,
                active_gait_generation,
                active_gait_fitness,
                active_gait_model_version,
                streamer: StreamerStats {
                    ticks_sent: counters[0],
                    late_ticks: counters[1],
                    missed_ticks: counters[2],
                    write_errors: counters[3],
                    guard_trips: counters[4],
                    gait_switches: counters[5],
                    lateness_p50_us: lateness[0],
                    lateness_p99_us: lateness[1],
                    lateness_max_us: lateness[2],
                    driver_state,
                },
                uptime_ms,
                driver,
                storage: StorageStatus {
                    failing,
                    failures,
                    last_checkpoint_unix_ns,
                },
                active_gait_source,
                optimum,
            },
        )
}

fn patch_strategy() -> impl Strategy<Value = LegPatch> {
    prop::array::uniform6(prop::option::of(-2000.0..2000.0f64)).prop_map(|values| {
        let mut patch = LegPatch::default();
        for (field, value) in Field::ALL.into_iter().zip(values) {
            if let Some(value) = value {
                patch.set(field, value);
            }
        }
        patch
    })
}

fn valid_capabilities() -> impl Strategy<Value = Capabilities> {
    plan_strategy().prop_flat_map(|plan| {
        prop::collection::vec(
            (
                0.0..1000.0f64,
                0.0..1.0f64,
                0.0..1000.0f64,
                0.0..1000.0f64,
                0.0..1000.0f64,
                0.0..1000.0f64,
            ),
            plan.legs(),
        )
        .prop_map(move |legs| {
            let legs = legs
                .into_iter()
                .map(
                    |(max_up, down_share, max_back, vertical_rate, horizontal_rate, lift_time)| {
                        LegCapabilities {
                            max_up,
                            max_down: max_up * down_share,
                            max_back,
                            vertical_rate,
                            horizontal_rate,
                            lift_time,
                        }
                    },
                )
                .collect();
            Capabilities::new(plan, legs).unwrap()
        })
    })
}

fn code_strategy() -> impl Strategy<Value = RejectionCode> {
    prop::sample::select(RejectionCode::ALL.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    #[test]
    fn gaits_round_trip(published in published_strategy()) {
        let sample = GaitSample::try_from(&published).unwrap();
        prop_assert_eq!(sample.start_words().len(), published.gait.start().len());
        // Unused entries are zero, so no stale words leak to readers that ignore the lengths.
        prop_assert!(sample.start[sample.start_len as usize..].iter().all(|&w| w == 0));
        prop_assert_eq!(PublishedGait::try_from(&sample).unwrap(), published);
    }

    #[test]
    fn refilling_a_sample_leaves_nothing_of_the_previous_gait(
        first in published_strategy(),
        second in published_strategy(),
    ) {
        let mut sample = GaitSample::try_from(&first).unwrap();
        sample.fill_from(&second).unwrap();
        prop_assert_eq!(sample, GaitSample::try_from(&second).unwrap());
    }

    #[test]
    fn statuses_round_trip(status in status_strategy()) {
        let sample = StatusSample::try_from(&status).unwrap();
        prop_assert_eq!(DaemonStatus::try_from(&sample).unwrap(), status);
    }

    #[test]
    fn update_commands_round_trip(
        plan in plan_strategy(),
        leg in prop::option::of(0usize..20),
        patch in patch_strategy(),
    ) {
        prop_assume!(!patch.is_empty());
        let selector = leg.map_or(LegSelector::All, LegSelector::One);
        let command = CapabilityCommand::Update { plan, selector, patch };
        let request = CapabilityRequest::try_from(&command).unwrap();
        let per_leg = LegPatches::for_selector(plan, selector, &patch);
        if let Ok(patches) = per_leg && !patch.is_empty() {
            let many = CapabilityCommand::UpdateLegs { plan, patches };
            let many_request = CapabilityRequest::try_from(&many).unwrap();
            prop_assert_eq!(many_request.op, OP_UPDATE_LEGS);
            prop_assert_eq!(CapabilityCommand::try_from(&many_request).unwrap(), many);
        }
        prop_assert_eq!(request.legs as usize, plan.legs());
        prop_assert_eq!(CapabilityCommand::try_from(&request).unwrap(), command);
    }

    #[test]
    fn replies_round_trip(
        capabilities in valid_capabilities(),
        model_version in any::<u64>(),
        rejection in prop::option::of((code_strategy(), "[ -~é]{0,80}")),
        changed in any::<bool>(),
    ) {
        let (outcome, changed) = match rejection {
            None => (Ok(()), changed),
            Some((code, message)) => (Err(Rejection::new(code, message)), false),
        };
        let reply = CapabilityReply { outcome, model_version, capabilities, changed };
        let response = CapabilityResponse::from(&reply);
        prop_assert_eq!(CapabilityReply::try_from(&response).unwrap(), reply);
    }
}

fn tripod_gait() -> PublishedGait {
    PublishedGait {
        model_version: 1,
        generation: 0,
        fitness: 9.5,
        gait: crate::gait::reference::tripod(),
        chromosome: ChromosomeRecord {
            kind: ChromosomeKind::Variable,
            coordinators: 0,
            inhibitors: 0,
            start: vec![],
            iterative: crate::gait::reference::tripod()
                .iterative()
                .iter()
                .map(|&activation| GeneRecord {
                    activation,
                    repetitions: 1,
                })
                .collect(),
        },
        published_unix_ns: 5,
        source: GaitSource::Cga,
    }
}

#[test]
fn gait_samples_refuse_what_is_not_a_gait() {
    let good = GaitSample::try_from(&tripod_gait()).unwrap();
    let decode = |edit: &dyn Fn(&mut GaitSample)| {
        let mut sample = good;
        edit(&mut sample);
        PublishedGait::try_from(&sample).unwrap_err()
    };
    assert_eq!(decode(&|s| s.legs = 7), WireError::BodyPlan(7));
    assert_eq!(decode(&|s| s.source = 2), WireError::GaitSource(2));
    assert_eq!(
        decode(&|s| s.chromosome_kind = 2),
        WireError::ChromosomeKind(2)
    );
    assert_eq!(
        decode(&|s| s.start_len = MAX_SECTION_LEN as u32 + 1),
        WireError::TooLong {
            what: "start section length",
            len: MAX_SECTION_LEN + 1,
            max: MAX_SECTION_LEN
        }
    );
    assert_eq!(
        decode(&|s| s.iterative_len = 0),
        WireError::Gait(GaitError::EmptyIterative)
    );
    // Bit 12 does not exist on a six-legged robot.
    let out_of_range = decode(&|s| s.iterative[1] = 0x1000);
    assert!(
        matches!(
            &out_of_range,
            WireError::Gait(GaitError::Activation {
                line: 2,
                source: ActivationError::OutOfRange { word: 0x1000, .. }
            })
        ),
        "{out_of_range:?}"
    );
    assert_eq!(
        decode(&|s| s.iterative_genes[3].activation = 0xF000).to_string(),
        "iterative gene 3: activation word 0xf000 sets bits beyond the 12 of a 6-legged robot"
    );
    assert!(matches!(
        decode(&|s| s.iterative_gene_count = MAX_GENES as u32 + 1),
        WireError::TooLong {
            what: "iterative gene count",
            ..
        }
    ));
}

#[test]
fn gaits_that_do_not_fit_are_refused_on_encoding() {
    let mut published = tripod_gait();
    published.chromosome.start = vec![published.chromosome.iterative[0]; MAX_GENES + 1];
    assert_eq!(
        GaitSample::try_from(&published).unwrap_err(),
        WireError::TooLong {
            what: "start gene count",
            len: MAX_GENES + 1,
            max: MAX_GENES
        }
    );
    let mut published = tripod_gait();
    published.chromosome.iterative[1].activation = Activation(0x2000);
    assert!(matches!(
        GaitSample::try_from(&published).unwrap_err(),
        WireError::GeneWord {
            section: "iterative",
            index: 1,
            ..
        }
    ));
}

#[test]
fn status_samples_refuse_bad_names_and_states() {
    let mut status = DaemonStatus {
        driver: "x".repeat(DRIVER_NAME_CAPACITY + 1),
        ..DaemonStatus::default()
    };
    assert_eq!(
        StatusSample::try_from(&status).unwrap_err(),
        WireError::TooLong {
            what: "driver name length",
            len: DRIVER_NAME_CAPACITY + 1,
            max: DRIVER_NAME_CAPACITY
        }
    );
    status.driver = "sim".to_string();
    let good = StatusSample::try_from(&status).unwrap();
    let mut bad = good;
    bad.driver_state = 4;
    assert_eq!(
        DaemonStatus::try_from(&bad).unwrap_err(),
        WireError::DriverState(4)
    );
    let mut bad = good;
    bad.driver_name[0] = 0xFF;
    assert_eq!(
        DaemonStatus::try_from(&bad).unwrap_err(),
        WireError::NotUtf8 {
            what: "driver name"
        }
    );
    let mut bad = good;
    bad.driver_name_len = DRIVER_NAME_CAPACITY as u8 + 1;
    assert!(matches!(
        DaemonStatus::try_from(&bad).unwrap_err(),
        WireError::TooLong { .. }
    ));
    let refused = |edit: &dyn Fn(&mut StatusSample)| {
        let mut bad = good;
        edit(&mut bad);
        DaemonStatus::try_from(&bad).unwrap_err()
    };
    assert_eq!(
        refused(&|s| s.optimum_state = 4),
        WireError::OptimumState(4)
    );
    assert_eq!(
        refused(&|s| s.active_gait_source = 2),
        WireError::GaitSource(2)
    );
    assert_eq!(
        refused(&|s| s.certified_optimal = 2),
        WireError::Flag {
            what: "certified_optimal",
            value: 2
        }
    );
    assert_eq!(
        refused(&|s| s.learner_idle = 7),
        WireError::Flag {
            what: "learner_idle",
            value: 7
        }
    );
}

#[test]
fn malformed_requests_name_their_fault_and_code() {
    let update = CapabilityRequest {
        op: OP_UPDATE_LEG,
        legs: 6,
        field_mask: 0b100,
        leg: 3,
        values: [0.0, 0.0, 3.5, 0.0, 0.0, 0.0],
        ..CapabilityRequest::read(None)
    };
    assert_eq!(
        CapabilityCommand::try_from(&update).unwrap(),
        CapabilityCommand::Update {
            plan: BodyPlan::Six,
            selector: LegSelector::One(3),
            patch: LegPatch {
                max_back: Some(3.5),
                ..LegPatch::default()
            },
        }
    );
    let cases = [
        (
            CapabilityRequest { op: 4, ..update },
            RequestError::UnknownOperation(4),
        ),
        (
            CapabilityRequest {
                op: OP_UPDATE_LEGS,
                ..update
            },
            RequestError::NoFields,
        ),
        (
            CapabilityRequest {
                op: OP_UPDATE_LEGS,
                leg_field_masks: [0, 0, 0x40, 0, 0, 0, 0, 0],
                ..update
            },
            RequestError::UnknownLegFieldBits { leg: 2, mask: 0x40 },
        ),
        (
            CapabilityRequest {
                field_mask: 0x41,
                ..update
            },
            RequestError::UnknownFieldBits(0x41),
        ),
        (
            CapabilityRequest {
                field_mask: 0,
                ..update
            },
            RequestError::NoFields,
        ),
        (
            CapabilityRequest { legs: 0, ..update },
            RequestError::BodyPlan(0),
        ),
        (
            CapabilityRequest { legs: 7, ..update },
            RequestError::BodyPlan(7),
        ),
        (
            CapabilityRequest {
                legs: 4,
                ..CapabilityRequest::read(None)
            },
            RequestError::BodyPlan(4),
        ),
    ];
    for (request, expected) in cases {
        assert_eq!(CapabilityCommand::try_from(&request).unwrap_err(), expected);
    }
    assert_eq!(
        RequestError::BodyPlan(7).code(),
        RejectionCode::WrongBodyPlan
    );
    assert_eq!(
        RequestError::NoFields.code(),
        RejectionCode::MalformedRequest
    );
    // A read ignores the fields an update would use.
    let read = CapabilityRequest {
        field_mask: 0xFF,
        leg: 99,
        ..CapabilityRequest::read(Some(BodyPlan::Eight))
    };
    assert_eq!(
        CapabilityCommand::try_from(&read).unwrap(),
        CapabilityCommand::Read
    );
    assert_eq!(read.expected_plan(), Ok(Some(BodyPlan::Eight)));
}

#[test]
fn long_messages_are_cut_at_a_character_boundary() {
    let message = "é".repeat(200); // 400 bytes
    let reply = CapabilityReply::rejected(
        Rejection::new(RejectionCode::InvalidValue, message.clone()),
        4,
        Capabilities::defaults(BodyPlan::Six),
    );
    let response = CapabilityResponse::from(&reply);
    assert_eq!(response.message_len, 256);
    let back = CapabilityReply::try_from(&response).unwrap();
    assert_eq!(back.outcome.unwrap_err().message, "é".repeat(128));
}

#[test]
fn malformed_responses_are_refused() {
    let reply = CapabilityReply::accepted(2, Capabilities::defaults(BodyPlan::Eight));
    let good = CapabilityResponse::from(&reply);
    assert_eq!(good.legs, 8);
    assert_eq!(good.code, 0);
    let decode = |edit: &dyn Fn(&mut CapabilityResponse)| {
        let mut response = good;
        edit(&mut response);
        CapabilityReply::try_from(&response).unwrap_err()
    };
    assert_eq!(decode(&|r| r.accepted = 2), WireError::AcceptedFlag(2));
    assert_eq!(
        decode(&|r| {
            r.accepted = RESPONSE_REJECTED;
            r.code = 9;
        }),
        WireError::RejectionCode(9)
    );
    assert_eq!(decode(&|r| r.changed = 2), WireError::ChangedFlag(2));
    assert_eq!(decode(&|r| r.legs = 5), WireError::BodyPlan(5));
    assert!(matches!(
        decode(&|r| r.capabilities[6].max_back = f64::NAN),
        WireError::Capabilities(CapabilityError::NotFinite { leg: 6, .. })
    ));
    let unknown_leg = CapabilityError::Body(BodyError::UnknownLeg { leg: 9, legs: 8 });
    assert_eq!(
        Rejection::from(&unknown_leg).code,
        RejectionCode::UnknownLeg
    );
}

#[test]
fn type_names_are_stable() {
    // SAFETY: `type_name` is unsafe only because implementing it wrongly is; calling it is not.
    let names = unsafe {
        [
            GaitSample::type_name(),
            StatusSample::type_name(),
            CapabilityRequest::type_name(),
            CapabilityResponse::type_name(),
        ]
    };
    assert_eq!(
        names,
        [
            "gaitd.GaitSample.v1",
            "gaitd.StatusSample.v3",
            "gaitd.CapabilityRequest.v3",
            "gaitd.CapabilityResponse.v3"
        ]
    );
}
