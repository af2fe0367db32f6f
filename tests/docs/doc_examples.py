#!/usr/bin/python3
"""Runs the shell examples of README.md and docs/*.md as a reader would type them.

Every fenced block whose info string is `sh` is an example. Each one is
  * parsed by `bash -n`;
  * checked: every program of the project it calls (build/bin/X, $B/X, a bare bailando* name,
    scripts/X, docker/X, tools/X.py) exists, and every --flag given to one of the project's
    binaries or Python tools is one that program's --help (--helpfull for absl flags) lists;
  * run, unless the line before the fence says otherwise:
        <!-- doc-example: check (why it is not run) -->     parsed and checked only
        <!-- doc-example: with-server -->                   run while a demo server listens on
                                                            localhost:50051 (gRPC), 8080 (HTTP)
        <!-- doc-example: serves http://HOST:PORT/PATH -->  starts a server: passes once the URL
                                                            answers 200, then the server is stopped
    A run happens in a scratch folder (one per document, blocks in order) that looks like the
    repository root (models/, configs/, scripts/, tools/, tests/, web/ and build/ linked) and
    holds the files the docs name: song.flac, song.ogg, song.wav (an 8 s clip of tests/data),
    music.npy (its features). `bailando*` is on PATH, and so is an `arecord` that plays song.wav
    instead of a microphone. Each block runs under `bash -eu` (a failing command fails the block;
    no pipefail, as in a reader's shell, so `curl ... | head -n 2` is fine) in its own process
    group, which is killed when the block ends (a server a block starts with & does not outlive
    it).

Usage: doc_examples.py --source DIR --build DIR [--only FILE] [--list]
Exit status 0 when every example passes; the failures are printed with their file and line.
"""
import argparse
import os
import re
import shlex
import shutil
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request

ANNOTATION = re.compile(r"<!--\s*doc-example:\s*(check|with-server|serves)\b\s*(.*?)\s*-->")
BLOCK_TIMEOUT_SECONDS = 300
SERVER_READY_SECONDS = 60
# The fixture clip: 8 s of real music (tests/data/README.md says where it comes from).
FIXTURE_CLIP = "tests/data/audio/media_threat_80s_8s.flac"
LINKED = ["models", "configs", "scripts", "tools", "tests", "web", "docker", "deploy", "proto"]


class Block:
    def __init__(self, doc, line, text, mode, argument):
        self.doc, self.line, self.text, self.mode, self.argument = doc, line, text, mode, argument

    def where(self):
        return f"{self.doc}:{self.line}"


def read_blocks(source, doc):
    """The ```sh blocks of one Markdown file, with the annotation on the line before each."""
    blocks, lines = [], open(os.path.join(source, doc), encoding="utf-8").read().split("\n")
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```sh":
            previous = lines[i - 1].strip() if i > 0 else ""
            match = ANNOTATION.search(previous)
            mode, argument = (match.group(1), match.group(2)) if match else ("run", "")
            end = i + 1
            while end < len(lines) and lines[end].strip() != "```":
                end += 1
            blocks.append(Block(doc, i + 1, "\n".join(lines[i + 1:end]) + "\n", mode, argument))
            i = end
        i += 1
    return blocks


def commands(text):
    """The simple commands of a block, as lists of words (continuations joined, comments and
    redirections dropped)."""
    result = []
    for line in text.replace("\\\n", " ").split("\n"):
        lexer = shlex.shlex(line, posix=True, punctuation_chars=";&|()<>")
        lexer.commenters = "#"
        words, skip_target = [], False
        for token in lexer:
            if set(token) <= set(";&|()"):
                if words:
                    result.append(words)
                words = []
            elif set(token) <= set("<>"):
                skip_target = True  # the next word is where output goes, not an argument
            elif skip_target:
                skip_target = False
            else:
                words.append(token)
        if words:
            result.append(words)
    return result


class Programs:
    """Finds the project's programs a command names, and the flags each accepts."""

    def __init__(self, source, build):
        self.source, self.build, self.help_cache = source, build, {}

    def resolve(self, words, variables):
        """(path, kind, argument index) of the project program a command runs, or None."""
        i = 0
        while i < len(words) and re.match(r"^[A-Za-z_][A-Za-z0-9_]*=", words[i]):
            name, value = words[i].split("=", 1)
            variables[name] = value
            i += 1
        if i < len(words) and words[i] in ("sudo", "until", "while", "if", "then", "do", "!"):
            i += 1
        if i >= len(words):
            return None
        word = re.sub(r"\$\{?([A-Za-z_]+)\}?", lambda m: variables.get(m.group(1), m.group(0)),
                      words[i])
        if word == "/usr/bin/python3" and i + 1 < len(words):
            i, word = i + 1, words[i + 1]
        if word.startswith("build/bin/"):
            return os.path.join(self.build, "bin", word[len("build/bin/"):]), "binary", i
        if re.match(r"^bailando[-a-z]*$", word):
            return os.path.join(self.build, "bin", word), "binary", i
        if re.match(r"^(scripts|docker|tools)/", word):
            return os.path.join(self.source, word), ("python" if word.endswith(".py") else
                                                     "script"), i
        return None

    def help_text(self, path, kind, subcommand):
        key = (path, subcommand)
        if key not in self.help_cache:
            if kind == "python":
                argv = ["/usr/bin/python3", path, "--help"]
            else:
                argv = [path] + ([subcommand] if subcommand else []) + ["--help"]
            run = subprocess.run(argv, capture_output=True, text=True, timeout=120)
            text = run.stdout + run.stderr
            if "Try --helpfull" in text:  # absl flags: --help lists only the main file's flags
                run = subprocess.run([path, "--helpfull"], capture_output=True, text=True,
                                     timeout=120)
                text = run.stdout + run.stderr
            self.help_cache[key] = text
        return self.help_cache[key]

    def check(self, words, variables):
        """Problems with one command: a missing program or a flag its help does not list."""
        found = self.resolve(words, variables)
        if not found:
            return []
        path, kind, index = found
        if not os.path.exists(path):
            return [f"{words[index]}: no such program ({os.path.relpath(path, self.source)})"]
        if kind == "script":
            return []
        arguments = words[index + 1:]
        subcommand = ""
        if os.path.basename(path) == "bailando" and arguments and not arguments[0].startswith("-"):
            subcommand = arguments[0]
        text = self.help_text(path, kind, subcommand)
        problems = []
        for argument in arguments:
            flag = re.match(r"^\[?--([A-Za-z0-9][-_A-Za-z0-9]*)", argument)
            if not flag:
                continue
            name = flag.group(1)
            if not re.search(r"(^|[\s,\[])--?" + re.escape(name) + r"($|[\s=,\]])", text, re.M):
                label = f"{os.path.basename(path)} {subcommand}".strip()
                problems.append(f"{label}: --{name} is not in its --help")
        return problems


def make_workspace(source, build, root):
    for name in LINKED:
        os.symlink(os.path.join(source, name), os.path.join(root, name))
    os.symlink(build, os.path.join(root, "build"))
    shutil.copy(os.path.join(source, FIXTURE_CLIP), os.path.join(root, "song.flac"))
    for extension in ("ogg", "wav"):
        subprocess.run(["ffmpeg", "-loglevel", "error", "-i", "song.flac",
                        f"song.{extension}"], cwd=root, check=True)
    subprocess.run([os.path.join(build, "bin", "bailando"), "features", "song.flac", "--out",
                    "music.npy"], cwd=root, check=True, capture_output=True)
    fake_bin = os.path.join(root, ".doc-bin")
    os.mkdir(fake_bin)
    # arecord -f S16_LE -r RATE -c CHANNELS: the clip as that PCM on stdout, then the end.
    with open(os.path.join(fake_bin, "arecord"), "w") as f:
        f.write('#!/bin/sh\nrate=44100; ch=2\nwhile [ $# -gt 0 ]; do case "$1" in\n'
                '  -r) rate=$2; shift;; -c) ch=$2; shift;; esac; shift; done\n'
                'exec ffmpeg -loglevel error -i song.wav -f s16le -ar "$rate" -ac "$ch" -\n')
    os.chmod(os.path.join(fake_bin, "arecord"), 0o755)
    return fake_bin


def wait_for_url(url, deadline, process):
    while time.time() < deadline:
        if process.poll() is not None:
            return False
        try:
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return True
        except OSError:
            pass
        time.sleep(0.3)
    return False


def kill_group(process):
    try:
        os.killpg(process.pid, signal.SIGTERM)
        process.wait(timeout=20)
    except (ProcessLookupError, subprocess.TimeoutExpired):
        try:
            os.killpg(process.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    process.wait()


def start(argv, cwd, env, log):
    return subprocess.Popen(argv, cwd=cwd, env=env, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)


def run_block(block, root, env, build):
    """None when the block passed, else what went wrong (with the tail of its output)."""
    log_path = os.path.join(root, f".doc-log-{block.line}")
    with open(log_path, "w") as log:
        server = None
        if block.mode == "with-server":
            server = start([os.path.join(build, "bin", "bailando-server"), "--model_dir",
                            "models/demo", "--listen", "127.0.0.1:50051", "--metrics_listen",
                            "127.0.0.1:9090", "--http_listen", "127.0.0.1:8080"], root, env, log)
            if not wait_for_url("http://127.0.0.1:8080/readyz",
                                time.time() + SERVER_READY_SECONDS, server):
                kill_group(server)
                return "the demo server for this block did not become ready"
        process = start(["bash", "-eu", "-c", block.text], root, env, log)
        try:
            if block.mode == "serves":
                ok = wait_for_url(block.argument, time.time() + SERVER_READY_SECONDS, process)
                failure = None if ok else f"{block.argument} did not answer 200"
            else:
                try:
                    code = process.wait(timeout=BLOCK_TIMEOUT_SECONDS)
                    failure = None if code == 0 else f"exit status {code}"
                except subprocess.TimeoutExpired:
                    failure = f"still running after {BLOCK_TIMEOUT_SECONDS} s"
        finally:
            kill_group(process)
            if server:
                kill_group(server)
    if failure:
        tail = open(log_path, errors="replace").read()[-3000:]
        return f"{failure}; output:\n{tail}"
    return None


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--source", required=True)
    parser.add_argument("--build", required=True)
    parser.add_argument("--only", help="one document, e.g. docs/service.md")
    parser.add_argument("--list", action="store_true", help="list the examples and their modes")
    args = parser.parse_args()
    source, build = os.path.abspath(args.source), os.path.abspath(args.build)
    docs = ["README.md"] + sorted("docs/" + f for f in os.listdir(os.path.join(source, "docs"))
                                  if f.endswith(".md"))
    if args.only:
        docs = [args.only]
    programs = Programs(source, build)
    failures, counts = [], {"run": 0, "check": 0}
    for doc in docs:
        blocks = read_blocks(source, doc)
        if args.list:
            for block in blocks:
                print(f"{block.where()}: {block.mode} {block.argument}")
            continue
        root = None
        for block in blocks:
            syntax = subprocess.run(["bash", "-n"], input=block.text, capture_output=True,
                                    text=True)
            if syntax.returncode:
                failures.append(f"{block.where()}: bash -n: {syntax.stderr.strip()}")
                continue
            variables = {}
            problems = [p for words in commands(block.text) for p in programs.check(words,
                                                                                  variables)]
            failures += [f"{block.where()}: {p}" for p in problems]
            if block.mode == "check" or problems:
                counts["check"] += 1
                continue
            if root is None:
                scratch = os.path.join(build, "test-tmp")  # the tests' convention
                os.makedirs(scratch, exist_ok=True)
                root = tempfile.mkdtemp(prefix="doc-examples-", dir=scratch)
                fake_bin = make_workspace(source, build, root)
                env = dict(os.environ)
                env["PATH"] = f"{fake_bin}:{os.path.join(build, 'bin')}:{env['PATH']}"
            started = time.time()
            failure = run_block(block, root, env, build)
            counts["run"] += 1
            status = "ok" if failure is None else "FAILED"
            print(f"{block.where()}: ran, {status} ({time.time() - started:.1f} s)", flush=True)
            if failure:
                failures.append(f"{block.where()}: {failure}")
        if root and not os.environ.get("BAILANDO_KEEP_TEST_FILES"):
            shutil.rmtree(root, ignore_errors=True)
    if args.list:
        return 0
    print(f"doc examples: {counts['run']} run, {counts['check']} checked only, "
          f"{len(failures)} problems")
    for failure in failures:
        print(f"FAIL {failure}")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
