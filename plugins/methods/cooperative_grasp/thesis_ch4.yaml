# The thesis's numbers of ch. 4 (cooperative grasping, Extended Patch vs Single Point), for
# `softlab reproduce thesis`. Format: softlab.reproduce's docstring and docs/reproduce.md.
# Characterization: Fig. 4.7's means over 5 trials per task and controller; pick-and-place:
# Table 4.1 (test phase) and §4.4.2.1's comparisons, Table 4.2's SPARC ratios (EP/SP).
# The protocols set no seed: seed 0, as docs/ch4_cooperative_grasping.md's results.
format: 1
chapter: 4
title: Cooperative grasping with the Extended Patch
docs: docs/ch4_cooperative_grasping.md
protocols:
  characterization:
    file: ch4_characterization.yaml
    seed: 0
    quick: {phases.0.repetitions: 1}
  pick_and_place:
    file: ch4_pick_and_place.yaml
    seed: 0
    quick: {participants.count: 2}
  sensitivity:
    file: ch4_sensitivity.yaml
    seed: 0
results:
  - {quantity: "task x, SP: completion time t (s)", source: "§4.4.1, Fig. 4.7", thesis: 16.34, protocol: characterization,
     value: {path: [method, characterization, {task: x, controller: sp}, t, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task x, SP: force |f| (N)", source: "§4.4.1, Fig. 4.7", thesis: 8.66, protocol: characterization,
     value: {path: [method, characterization, {task: x, controller: sp}, f, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task x, EP: completion time t (s)", source: "§4.4.1, Fig. 4.7", thesis: 18.77, protocol: characterization,
     value: {path: [method, characterization, {task: x, controller: ep}, t, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task x, EP: force |f| (N)", source: "§4.4.1, Fig. 4.7", thesis: 7.83, protocol: characterization,
     value: {path: [method, characterization, {task: x, controller: ep}, f, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task y, SP: completion time t (s)", source: "§4.4.1, Fig. 4.7", thesis: 25.93, protocol: characterization,
     value: {path: [method, characterization, {task: y, controller: sp}, t, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task y, SP: force |f| (N)", source: "§4.4.1, Fig. 4.7", thesis: 7.68, protocol: characterization,
     value: {path: [method, characterization, {task: y, controller: sp}, f, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task y, EP: completion time t (s)", source: "§4.4.1, Fig. 4.7", thesis: 18.16, protocol: characterization,
     value: {path: [method, characterization, {task: y, controller: ep}, t, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task y, EP: force |f| (N)", source: "§4.4.1, Fig. 4.7", thesis: 7.84, protocol: characterization,
     value: {path: [method, characterization, {task: y, controller: ep}, f, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task z, SP: completion time t (s)", source: "§4.4.1, Fig. 4.7", thesis: 18.30, protocol: characterization,
     value: {path: [method, characterization, {task: z, controller: sp}, t, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task z, SP: force |f| (N)", source: "§4.4.1, Fig. 4.7", thesis: 2.29, protocol: characterization,
     value: {path: [method, characterization, {task: z, controller: sp}, f, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task z, EP: completion time t (s)", source: "§4.4.1, Fig. 4.7", thesis: 19.05, protocol: characterization,
     value: {path: [method, characterization, {task: z, controller: ep}, t, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task z, EP: force |f| (N)", source: "§4.4.1, Fig. 4.7", thesis: 2.48, protocol: characterization,
     value: {path: [method, characterization, {task: z, controller: ep}, f, mean]}, band: {rel: 0.3}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "task x, SP: drift along y, diff (m)", source: "§4.4.1, Fig. 4.7", thesis: 0.067, protocol: characterization,
     value: {path: [method, characterization, {task: x, controller: sp}, diff, 1]}, band: {abs: 0.03}, docs: "#characterization-fig-47-one-skilled-virtual-operator-5-trials-each"}
  - {quantity: "test phase, SP: completion time t (s)", source: "§4.4.2.1, Table 4.1", thesis: 47.41, protocol: pick_and_place,
     value: {path: [method, pick_and_place, table_4_1, sp, t]}, band: {rel: 0.25}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "test phase, EP: completion time t (s)", source: "§4.4.2.1, Table 4.1", thesis: 39.78, protocol: pick_and_place,
     value: {path: [method, pick_and_place, table_4_1, ep, t]}, band: {rel: 0.25}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "test phase, SP: force f (N)", source: "§4.4.2.1, Table 4.1", thesis: 6.45, protocol: pick_and_place,
     value: {path: [method, pick_and_place, table_4_1, sp, f]}, band: {rel: 0.25}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "test phase, EP: force f (N)", source: "§4.4.2.1, Table 4.1", thesis: 6.41, protocol: pick_and_place,
     value: {path: [method, pick_and_place, table_4_1, ep, f]}, band: {rel: 0.25}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "test phase, participants faster with EP (of 10)", source: "§4.4.2.1", thesis: 7, thesis_text: 7/10,
     protocol: pick_and_place, value: {path: [method, pick_and_place, comparisons, test_phase, faster_with_ep]},
     band: {abs: 2}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "test phase, mean SP − EP time (s)", source: "§4.4.2.1", thesis: 11.6, protocol: pick_and_place,
     value: {path: [method, pick_and_place, comparisons, test_phase, mean_sp_minus_ep_s]}, band: {abs: 5}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "the 5 who began with EP: mean SP − EP time (s)", source: "§4.4.2.1", thesis: 7.6, protocol: pick_and_place,
     value: {path: [method, pick_and_place, comparisons, began_with_ep, mean_sp_minus_ep_s]}, band: {abs: 5}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SP: final detachment about y (°)", source: "§4.4.2.2", thesis: 30.1, protocol: pick_and_place,
     value: {path: [method, pick_and_place, precision_and_contact, sp, detach_y_deg]}, band: {abs: 10}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "EP: final detachment about x (°)", source: "§4.4.2.2", thesis: 11.4, protocol: pick_and_place,
     value: {path: [method, pick_and_place, precision_and_contact, ep, detach_x_deg]}, band: {abs: 5}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "placement error, EP (m)", source: "§4.4.2.2", thesis: 0.004, thesis_text: ~0.4 cm, protocol: pick_and_place,
     value: {path: [method, pick_and_place, precision_and_contact, ep, placement_error_m]}, band: {abs: 0.003}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SPARC EP/SP along x, all participants", source: "§4.4.2.3", thesis: 0.85, protocol: pick_and_place,
     value: {path: [method, pick_and_place, sparc, all, x, ep_over_sp]}, band: {rel: 0.15}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SPARC EP/SP along x, the three fastest", source: "§4.4.2.3", thesis: 1.23, protocol: pick_and_place,
     value: {path: [method, pick_and_place, sparc, three_fastest, x, ep_over_sp]}, band: {rel: 0.15}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SPARC EP/SP along y, all participants", source: "§4.4.2.3", thesis: 0.99, protocol: pick_and_place,
     value: {path: [method, pick_and_place, sparc, all, y, ep_over_sp]}, band: {rel: 0.15}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SPARC EP/SP along y, the three fastest", source: "§4.4.2.3", thesis: 1.07, protocol: pick_and_place,
     value: {path: [method, pick_and_place, sparc, three_fastest, y, ep_over_sp]}, band: {rel: 0.15}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SPARC EP/SP along z, all participants", source: "§4.4.2.3", thesis: 1.02, protocol: pick_and_place,
     value: {path: [method, pick_and_place, sparc, all, z, ep_over_sp]}, band: {rel: 0.15}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
  - {quantity: "SPARC EP/SP along z, the three fastest", source: "§4.4.2.3", thesis: 2.08, protocol: pick_and_place,
     value: {path: [method, pick_and_place, sparc, three_fastest, z, ep_over_sp]}, band: {rel: 0.15}, docs: "#pick-and-place-442-10-naive-virtual-participants"}
