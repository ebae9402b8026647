// Starts `graphrun serve` on a copy of a graph in a scratch folder, on a free port, and
// reads the address and the token it prints.
import { spawn } from 'node:child_process';
import { copyFileSync, cpSync, existsSync, mkdirSync, mkdtempSync, readFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, dirname, join, resolve } from 'node:path';

export const REPO = resolve(new URL('../..', import.meta.url).pathname);
export const GRAPHRUN = process.env.GRAPHRUN || join(REPO, 'build/bin/graphrun');

// Copies `graph` (relative to the repo) to SCRATCH/graphs/, with the scenes/ and parts/
// folders beside it when it names a file there, and serves it from SCRATCH (the graph's own `out/...`
// paths land there). With `open: false` the copy is left out and graphrun serve opens no
// file, in SCRATCH/graphs, where a new graph is saved.
export async function serve(graph, { webDir, open = true } = {}) {
  const scratch = mkdtempSync(join(tmpdir(), 'mxr-editor-'));
  mkdirSync(join(scratch, 'graphs'));
  const file = join(scratch, 'graphs', basename(graph));
  const text = readFileSync(join(REPO, graph), 'utf8');
  for (const folder of ['scenes', 'parts']) {
    const beside = join(REPO, dirname(graph), folder);
    if (text.includes(`${folder}/`) && existsSync(beside)) cpSync(beside, join(scratch, 'graphs', folder), { recursive: true });
  }
  const args = ['serve', '--port', '0'];
  if (open) {
    copyFileSync(join(REPO, graph), file);
    args.push(join('graphs', basename(graph)));
  }
  if (webDir) args.push('--web', webDir);
  // A run that renders makes a GL context, and Mesa's llvmpipe leaks per context from JIT
  // code LeakSanitizer cannot name (tests/render/mesa_leak.cpp): leak checks off for this
  // server only, where it is built with ASan; its address and UB checks stay on.
  const env = { ...process.env, ASAN_OPTIONS: [process.env.ASAN_OPTIONS, 'detect_leaks=0'].filter(Boolean).join(':') };
  const proc = spawn(GRAPHRUN, args, { cwd: open ? scratch : join(scratch, 'graphs'), env, stdio: ['ignore', 'pipe', 'pipe'] });
  let log = '';
  const ready = new Promise((ok, fail) => {
    const timer = setTimeout(() => fail(new Error(`graphrun serve printed no address in 20 s:\n${log}`)), 20000);
    proc.stderr.on('data', (chunk) => {
      log += chunk;
      const url = /editing .* at (http:\/\/\S+\/)/.exec(log), token = /token for scripts .*: ([0-9a-f]+)/.exec(log);
      if (url && token) {
        clearTimeout(timer);
        ok({ url: url[1], token: token[1] });
      }
    });
    proc.on('exit', (code) => fail(new Error(`graphrun serve exited (${code}):\n${log}`)));
  });
  const { url, token } = await ready;
  return {
    url,
    token,
    file,
    scratch,
    log: () => log,
    async stop() {
      if (proc.exitCode !== null) return proc.exitCode;
      const exited = new Promise((ok) => proc.on('exit', (code) => ok(code)));
      proc.kill('SIGTERM'); // graphrun drains on it as on SIGINT, which a shell may leave ignored
      return exited;
    },
  };
}
