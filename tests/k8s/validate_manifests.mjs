// Validates deploy/k8s/ offline against the Kubernetes API schemas (the npm package
// kubernetes-models, which bundles them with a JSON-schema validator), checks what the manifests
// promise (3 replicas, probes, resources, grace period, PDB and Service selectors, a PostgreSQL
// StatefulSet with a volume, the Secret's keys), that deploy/compose.yaml runs the same settings
// with three replicas behind one port, and that the real `ehatune serve` accepts the config file.
//
//   node validate_manifests.mjs NODE_MODULES_DIR DEPLOY_DIR EHATUNE_BINARY
// Exit status 0 when every check passes; prints one line per check and "N passed, M failed".

import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import { createRequire } from 'node:module';
import os from 'node:os';
import path from 'node:path';
import { pathToFileURL } from 'node:url';

const [modules, deployDir, ehatune] = process.argv.slice(2).map((a) => a && path.resolve(a));
if (!modules || !deployDir || !ehatune) {
  console.error('usage: node validate_manifests.mjs NODE_MODULES_DIR DEPLOY_DIR EHATUNE_BINARY');
  process.exit(2);
}
const YAML = createRequire(path.join(modules, 'noop.js'))('yaml');

let passed = 0;
let failed = 0;
function check(name, ok, detail = '') {
  if (ok) {
    passed++;
    console.log(`ok: ${name}`);
  } else {
    failed++;
    console.log(`FAILED: ${name}${detail ? ': ' + detail : ''}`);
  }
}

async function model(apiVersion, kind) {
  const group = apiVersion.includes('/') ? apiVersion : apiVersion;  // "apps/v1", "v1"
  const file = path.join(modules, 'kubernetes-models', group, 'index.js');
  if (!fs.existsSync(file)) return undefined;
  const mod = await import(pathToFileURL(file).href);
  return mod[kind];
}

const k8sDir = path.join(deployDir, 'k8s');
const docs = [];
for (const file of fs.readdirSync(k8sDir).filter((f) => f.endsWith('.yaml')).sort()) {
  for (const doc of YAML.parseAllDocuments(fs.readFileSync(path.join(k8sDir, file), 'utf8'))) {
    check(`${file} parses as YAML`, doc.errors.length === 0, doc.errors.map(String).join('; '));
    const object = doc.toJS();
    if (object) docs.push({ file, object });
  }
}

// Every object against its schema (the kustomization is not an API object: its files exist).
for (const { file, object } of docs) {
  const label = `${file}: ${object.kind} ${object.metadata?.name ?? ''}`;
  if (object.kind === 'Kustomization') {
    const listed = new Set(object.resources);
    const yamls = fs.readdirSync(k8sDir).filter((f) => f.endsWith('.yaml') && f !== file);
    check(`${label} lists every manifest`, yamls.every((f) => listed.has(f)), [...listed].join(','));
    continue;
  }
  const Model = await model(object.apiVersion, object.kind);
  if (!Model) {
    check(`${label}: known kind`, false, `no schema for ${object.apiVersion} ${object.kind}`);
    continue;
  }
  try {
    new Model(object).validate();
    check(`${label} is valid against the Kubernetes API schema`, true);
  } catch (e) {
    check(`${label} is valid against the Kubernetes API schema`, false, e.message);
  }
}

const find = (kind, name) => docs.find((d) => d.object.kind === kind && (!name || d.object.metadata.name === name))?.object;
const deployment = find('Deployment', 'ehatune');
const service = find('Service', 'ehatune');
const pdb = find('PodDisruptionBudget');
const configMap = find('ConfigMap', 'ehatune');
const secret = find('Secret', 'ehatune');
const postgres = find('StatefulSet');
const postgresService = find('Service', 'ehatune-postgres');
check('a Deployment, Service, PDB, ConfigMap, Secret and PostgreSQL StatefulSet are there',
      deployment && service && pdb && configMap && secret && postgres && postgresService);

const pod = deployment.spec.template.spec;
const container = pod.containers[0];
const labels = deployment.spec.template.metadata.labels;
const matches = (selector) => Object.entries(selector).every(([k, v]) => labels[k] === v);
check('the Deployment runs 3 replicas', deployment.spec.replicas === 3);
check('readiness is /readyz', container.readinessProbe?.httpGet?.path === '/readyz');
check('liveness is /healthz', container.livenessProbe?.httpGet?.path === '/healthz');
check('requests and limits are set',
      container.resources?.requests?.cpu && container.resources?.requests?.memory &&
          container.resources?.limits?.cpu && container.resources?.limits?.memory);
check('the SIGTERM grace period is longer than one iteration (>= 60 s)',
      pod.terminationGracePeriodSeconds >= 60);
check('the Service selects the replicas', matches(service.spec.selector));
check('the PDB selects the replicas and keeps 2', matches(pdb.spec.selector.matchLabels) && pdb.spec.minAvailable === 2);
check('the Secret holds the tokens and the database password',
      secret.stringData?.tokens && secret.stringData?.['db-password']);
const env = Object.fromEntries(container.env.map((e) => [e.name, e]));
check('PGPASSWORD comes from the Secret',
      env.PGPASSWORD?.valueFrom?.secretKeyRef?.name === 'ehatune' &&
          env.PGPASSWORD.valueFrom.secretKeyRef.key === 'db-password');
check('each replica is named after its pod', env.EHATUNE_REPLICA_ID?.valueFrom?.fieldRef?.fieldPath === 'metadata.name');
check('PostgreSQL keeps its data on a volume',
      postgres.spec.volumeClaimTemplates?.[0]?.spec?.resources?.requests?.storage &&
          postgres.spec.template.spec.containers[0].volumeMounts.some((m) => m.name === postgres.spec.volumeClaimTemplates[0].metadata.name));

/// `name = value` lines of a config file, as a map.
function settings(text) {
  const out = {};
  for (const line of text.split('\n')) {
    const l = line.replace(/#.*/, '').trim();
    if (!l) continue;
    const [k, ...v] = l.split('=');
    out[k.trim()] = v.join('=').trim();
  }
  return out;
}
const k8sConf = settings(configMap.data['ehatune.conf']);
const dbHost = (uri) => new URL(uri).hostname;
check('the ConfigMap names the PostgreSQL Service as the database',
      k8sConf.db?.startsWith('postgresql://') && dbHost(k8sConf.db) === postgresService.metadata.name);
check('the config file is mounted where the container reads it',
      container.args.join(' ').includes('/etc/ehatune/ehatune.conf') &&
          container.volumeMounts.some((m) => m.mountPath === '/etc/ehatune'));
check('the tokens file is where auth-tokens says',
      container.volumeMounts.some((m) => m.mountPath === path.dirname(k8sConf['auth-tokens'])));

// The real `ehatune serve` takes the config file (tokens from a temporary file).
const tmp = fs.mkdtempSync(path.join(os.tmpdir(), 'ehatune_k8s_'));
try {
  fs.writeFileSync(path.join(tmp, 'tokens'), 'a'.repeat(40) + '\n');
  const conf = configMap.data['ehatune.conf'].replace(k8sConf['auth-tokens'], path.join(tmp, 'tokens'));
  fs.writeFileSync(path.join(tmp, 'ehatune.conf'), conf);
  const out = execFileSync(ehatune, ['serve', '--config', path.join(tmp, 'ehatune.conf'), '--print-config'],
                           { encoding: 'utf8', env: { PATH: process.env.PATH } });
  check('ehatune serve --print-config accepts the ConfigMap', /lease-seconds = 15/.test(out) && /db = postgresql:\/\//.test(out), out);
} catch (e) {
  check('ehatune serve --print-config accepts the ConfigMap', false, String(e.stderr ?? e.message));
} finally {
  fs.rmSync(tmp, { recursive: true, force: true });
}

// deploy/compose.yaml: PostgreSQL plus 3 replicas behind one port, the same settings.
const compose = YAML.parse(fs.readFileSync(path.join(deployDir, 'compose.yaml'), 'utf8'), { merge: true });
const replicas = Object.keys(compose.services).filter((s) => s.startsWith('replica-'));
check('compose runs 3 replicas', replicas.length === 3);
check('compose runs PostgreSQL 15 on a volume',
      /^postgres:15/.test(compose.services.postgres.image) && compose.services.postgres.volumes?.length === 1);
const published = Object.values(compose.services).filter((s) => s.ports?.length);
check('compose publishes one port, the front\'s', published.length === 1 && compose.services.front.ports.length === 1);
check('every compose replica has its own id and the password',
      replicas.every((r) => compose.services[r].environment.EHATUNE_REPLICA_ID === r && compose.services[r].environment.PGPASSWORD));
const composeConf = settings(compose.configs['ehatune-conf'].content);
const same = (a, b) => {
  const strip = (m) => ({ ...m, db: m.db?.replace(/@[^:/]+/, '@HOST') });
  return JSON.stringify(strip(a)) === JSON.stringify(strip(b));
};
check('compose and Kubernetes run the same settings', same(composeConf, k8sConf),
      JSON.stringify(composeConf) + ' vs ' + JSON.stringify(k8sConf));
check('compose names its PostgreSQL service as the database', dbHost(composeConf.db) === 'postgres');
const nginx = compose.configs['nginx-conf'].content;
check('the front balances over the 3 replicas', replicas.every((r) => nginx.includes(`server ${r}:8080`)));

console.log(`${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
