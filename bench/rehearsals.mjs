// bench/rehearsals.mjs — the full rehearsal of issue 23 (make bench; make rehearsals
// alone): `shoal montecarlo` over REHEARSAL_RUNS (100) seeds of every example mission
// on every core, and the figures that must hold up: every run finished, no collision,
// no floor contact, the plan's duration and energy within 10 % of the achieved means
// (for the plans their planner calls feasible; an infeasible one must say why in each
// run's line), and the worst run's events per vehicle-hour per kind. Prints one block
// per mission and the runs that did not hold up with their lines (to replay: `shoal run
// MISSION --seed S`); exits non-zero when a target is missed. `make test` flies a
// short one of the same (tests/cli/test_cli.c, case "rehearsals").
import { execFileSync } from 'node:child_process';
import { readdirSync } from 'node:fs';
import { join, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';

const ROOT = join(dirname(fileURLToPath(import.meta.url)), '..');
const SHOAL = process.env.SHOAL_BIN || join(ROOT, 'build', 'shoal');
const RUNS = Number(process.env.REHEARSAL_RUNS || 100);
const ONLY = process.env.REHEARSAL_MISSIONS ? process.env.REHEARSAL_MISSIONS.split(',') : null;
const TOLERANCE = 0.10;

const dir = join(ROOT, 'examples', 'missions');
const missions = readdirSync(dir).filter((f) => f.endsWith('.json')).map((f) => f.slice(0, -5))
  .filter((m) => !ONLY || ONLY.includes(m)).sort();
let missed = 0;
console.log(`\nrehearsals: shoal montecarlo, ${RUNS} seeds of each example mission (seeds 1..${RUNS})`);
for (const m of missions) {
  const t0 = Date.now();
  const out = execFileSync(SHOAL, ['montecarlo', join(dir, `${m}.json`), '--runs', String(RUNS)], {
    env: { ...process.env, SHOAL_VEHICLE_DIR: process.env.SHOAL_VEHICLE_DIR || join(ROOT, 'engine', 'vehicles') },
    maxBuffer: 64 << 20,
  });
  const s = JSON.parse(out);
  const pct = (x) => `${x >= 0 ? '+' : ''}${(100 * x).toFixed(1)} %`;
  const checks = [
    ['finished', s.finished === s.runs, `${s.finished} of ${s.runs}`],
    ['collisions', s.collisions === 0, String(s.collisions)],
    ['floor contacts', s.floor_contacts === 0, String(s.floor_contacts)],
  ];
  if (s.plan_feasible) {
    checks.push(['duration vs plan', Math.abs(s.duration_vs_plan) <= TOLERANCE,
      `${pct(s.duration_vs_plan)} (mean ${s.duration_s.mean.toFixed(0)} s, plan ${s.planned_duration_s.toFixed(0)} s)`]);
    checks.push(['energy vs plan', Math.abs(s.energy_vs_plan) <= TOLERANCE,
      `${pct(s.energy_vs_plan)} (mean ${s.energy_wh_max.mean.toFixed(1)} Wh, plan ${s.planned_energy_wh_max.toFixed(1)} Wh)`]);
    checks.push(['runs short of the plan', s.problem_runs.length === 0, String(s.problem_runs.length)]);
  } else {
    checks.push(['infeasible plan: every short run says why', s.problem_runs.every((p) => /short of battery|ran its battery flat/.test(p.why)),
      `${s.problem_runs.length} runs short`]);
  }
  const ev = Object.entries(s.events_per_vehicle_hour).sort((a, b) => b[1].max_run - a[1].max_run)
    .map(([k, v]) => `${k} ${v.max_run.toFixed(1)}`).join(', ');
  const ca = s.closest_approach;
  console.log(`\n${m}  (${s.runs} runs, ${s.vehicle_hours.toFixed(0)} vehicle-hours, ${((Date.now() - t0) / 1000).toFixed(0)} s wall on ${s.threads} threads)`);
  for (const [name, ok, text] of checks) {
    console.log(`  ${name.padEnd(44)} ${text.padEnd(52)} ${ok ? 'met' : 'MISSED'}`);
    if (!ok) missed++;
  }
  console.log(`  closest approach ${ca ? `${ca.m.toFixed(2)} m (seed ${ca.seed}, vehicles ${ca.vehicles.join(' and ')}, ${ca.situation.join(' / ')})` : '— (one vehicle)'}`);
  console.log(`  coverage true ${s.coverage_fraction.mean.toFixed(5)}, believed ${s.coverage_believed.mean.toFixed(5)}, ` +
    `runs with nav error beyond the ${s.coverage_margin_m === null ? '?' : s.coverage_margin_m.toFixed(1)} m margin ${s.runs_nav_beyond_margin}, gaps ${s.gaps.mean.toFixed(2)} per run`);
  console.log(`  events per vehicle-hour, worst run: ${ev}`);
  for (const p of s.problem_runs) console.log(`  seed ${p.seed}: ${p.why}`);
}
console.log(missed ? `\nrehearsals: ${missed} targets MISSED` : '\nrehearsals: every target met');
process.exit(missed ? 1 : 0);
