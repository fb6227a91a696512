#!/usr/bin/env python3
"""Fault injection against the function server (transport_test_server: `hcm serve --role function`'s RunServe
with the real CommandIntake in front of a runner that works --work-ms per command) and the `hcm` command line.
Every scenario asserts the function's contract: every command answered "received" gets exactly one work
result, no command gets two, nothing answered busy / fatalError gets one. Loopback only; every wait bounded;
a fixed seed (printed) makes a failing run repeatable.

  fault_injection.py SCENARIO --server BIN --hcm BIN --pythonpath DIR --command JSON
  scenarios:
    kill9        kill -9 at 20 random points over 100 commands (issue #24, failure 1)
    oversized    200,000 duplicate properties: a bounded failed result, the next results still arrive (2)
    disk-full    the journal's file may not grow (prlimit RLIMIT_FSIZE on the running server): commands
                 refused with the reason, results still delivered, no torn record, restart works (3)
    disk-full-tmpfs  the same on a 16 KB tmpfs that fills up (ENOSPC), as in the issue; needs root (else
                 SKIPPED)
    concurrent   50 `hcm client send-command` processes at once on a loaded machine: 1 received, 49 busy (4)
    cli          one-line errors with exit 2, option validation, SIGTERM within 1 s, wrong token (6)
"""
import argparse
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from run_against_server import check, make_tls, run  # noqa: E402  (shared helpers of the transport tests)

SEED = 24
FAST_RECONNECT = [("grpc.initial_reconnect_backoff_ms", 50), ("grpc.max_reconnect_backoff_ms", 200)]


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    """transport_test_server on a fixed loopback port and journal, restartable, killable."""

    def __init__(self, binary, journal, port, work_ms):
        self.argv = [binary, "--listen", f"127.0.0.1:{port}", "--journal", journal, "--run-for", "300"]
        if work_ms:
            self.argv += ["--work-ms", str(work_ms)]
        self.address = f"127.0.0.1:{port}"
        self.process = None
        self.log = []

    def start(self):
        for _ in range(50):  # the port of a killed server may take a moment to be free again
            self.process = subprocess.Popen(self.argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
            line = self.process.stdout.readline()
            if "listening on" in line:
                threading.Thread(target=self._drain, args=(self.process,), daemon=True).start()
                return
            self.process.wait(timeout=10)
            self.log.append(self.process.stderr.read())
            time.sleep(0.05)
        sys.exit("FAILED: the server did not start: " + "".join(self.log[-1:]))

    def _drain(self, process):
        for line in process.stderr:
            self.log.append(line)

    def kill(self):
        self.process.send_signal(signal.SIGKILL)
        self.process.wait(timeout=10)

    def stop(self):
        if self.process and self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=10)
            except subprocess.TimeoutExpired:
                self.process.kill()


class Watcher:
    """An upper application's result stream: reconnects when the server goes, records every delivery, drops
    what it has already taken (same journal id and sequence, as hcm's FunctionClient does) and acknowledges."""

    def __init__(self, pb, address):
        self.pb = pb
        self.address = address
        self.taken = {}        # (journal id, sequence) -> command id
        self.redelivered = 0   # deliveries of something already taken (its acknowledgement was lost)
        self.lock = threading.Lock()
        self.stopping = False
        self.call = None
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self):
        grpc, function_pb2, function_pb2_grpc = self.pb
        with grpc.insecure_channel(self.address, options=FAST_RECONNECT) as channel:
            stub = function_pb2_grpc.ManipulationFunctionStub(channel)
            while not self.stopping:
                try:
                    self.call = stub.WatchWorkResults(function_pb2.WatchWorkResultsRequest(), wait_for_ready=True)
                    for delivery in self.call:
                        key = (delivery.journal_id, delivery.sequence)
                        with self.lock:
                            if key in self.taken:
                                self.redelivered += 1
                            else:
                                self.taken[key] = delivery.result
                        stub.AcknowledgeWorkResult(
                            function_pb2.AcknowledgeWorkResultRequest(command_id=delivery.result.command_id),
                            timeout=5)
                except grpc.RpcError:
                    time.sleep(0.02)

    def results(self, command_id=None):
        with self.lock:
            return [r for r in self.taken.values() if command_id is None or r.command_id == command_id]

    def wait_for(self, condition, timeout):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if condition():
                return True
            time.sleep(0.01)
        return condition()

    def close(self):
        self.stopping = True
        if self.call:
            self.call.cancel()
        self.thread.join(timeout=5)


def load_stubs(pythonpath):
    sys.path.insert(0, pythonpath)
    import grpc
    from hcm.v1 import function_pb2, function_pb2_grpc, types_pb2
    return grpc, function_pb2, function_pb2_grpc, types_pb2


def make_command(types_pb2, template, command_id):
    from google.protobuf import json_format
    command = json_format.Parse(template, types_pb2.WorkCommand())
    command.command_id = command_id
    return command


def send(stub, types_pb2, command, timeout=5.0):
    """'received', 'busy', 'fatalError: <why>' or 'error: <grpc code>'. Waits for a (re)starting server."""
    import grpc
    try:
        reception = stub.SendWorkCommand(command, timeout=timeout, wait_for_ready=True)
    except grpc.RpcError as error:
        return "error: " + error.code().name
    names = {types_pb2.WORK_COMMAND_RESPONSE_RECEIVED: "received", types_pb2.WORK_COMMAND_RESPONSE_BUSY: "busy",
             types_pb2.WORK_COMMAND_RESPONSE_FATAL_ERROR: "fatalError"}
    name = names.get(reception.response, "unspecified")
    return name + (": " + reception.message if name == "fatalError" else "")


def check_exactly_one(watcher, answers):
    """answers: command id -> how its SendWorkCommand ended. Prints the tally, asserts the contract."""
    counts = {}
    for result in watcher.results():
        counts[result.command_id] = counts.get(result.command_id, 0) + 1
    received = [c for c, a in answers.items() if a == "received"]
    unknown = [c for c, a in answers.items() if a.startswith("error")]
    refused = [c for c, a in answers.items() if a != "received" and not a.startswith("error")]
    duplicates = [c for c, n in counts.items() if n > 1]
    print(f"received {len(received)}, refused {len(refused)}, call failed (server killed) {len(unknown)} "
          f"(of which {sum(counts.get(c, 0) for c in unknown)} received before the kill); results "
          f"{sum(counts.values())}; duplicates {len(duplicates)}; redeliveries dropped by the client "
          f"{watcher.redelivered}")
    for c in refused:
        print(f"command {c}: {answers[c]}")
    missing = [c for c in received if counts.get(c, 0) != 1]
    check(not missing, f"exactly one result for every received command (not for {missing[:10]})")
    check(not duplicates, f"no command has two results ({duplicates[:10]})")
    check(all(counts.get(c, 0) == 0 for c in refused), "no result for a command answered busy / fatalError")
    strays = [c for c in counts if c not in answers]
    check(not strays, f"no result for a command never sent ({strays[:10]})")


def kill9(args, tmp):
    grpc, function_pb2, function_pb2_grpc, types_pb2 = load_stubs(args.pythonpath)
    rng = random.Random(SEED)
    work_ms = 25
    server = Server(args.server, os.path.join(tmp, "journal"), free_port(), work_ms)
    server.start()
    watcher = Watcher((grpc, function_pb2, function_pb2_grpc), server.address)
    template = open(args.command, encoding="utf-8").read()
    kill_at = dict((i, rng.uniform(0.0, 2.5 * work_ms / 1000.0)) for i in rng.sample(range(1, 101), 20))
    answers = {}
    try:
        with grpc.insecure_channel(server.address, options=FAST_RECONNECT) as channel:
            stub = function_pb2_grpc.ManipulationFunctionStub(channel)
            for command_id in range(1, 101):
                command = make_command(types_pb2, template, command_id)
                killer = None
                if command_id in kill_at:
                    # kill -9, then a restart on the same journal and port (a call waiting for the server
                    # then reaches the new one)
                    killer = threading.Timer(kill_at[command_id], lambda: (server.kill(), server.start()))
                    killer.start()
                answers[command_id] = send(stub, types_pb2, command)
                if killer:
                    killer.join()
                if answers[command_id] == "received":
                    check(watcher.wait_for(lambda: watcher.results(command_id), 10),
                          f"the result of command {command_id} arrives")
        settled = watcher.wait_for(
            lambda: all(watcher.results(c) for c, a in answers.items() if a == "received"), 20)
        time.sleep(0.3)  # let any (wrong) second result arrive
        print(f"seed {SEED}; kill -9 after {sorted(round(t * 1000) for t in kill_at.values())} ms of commands "
              f"{sorted(kill_at)}")
        check(settled, "every received command has its result")
        check_exactly_one(watcher, answers)
        restarted = [r for r in watcher.results() if r.errors and "was restarted" in r.errors[0].message]
        print(f"{len(restarted)} commands were received, then interrupted by a kill: failed naming the restart")
    finally:
        watcher.close()
        server.stop()
    print("PASSED")


def oversized(args, tmp):
    grpc, function_pb2, function_pb2_grpc, types_pb2 = load_stubs(args.pythonpath)
    server = Server(args.server, os.path.join(tmp, "journal"), free_port(), 0)
    server.start()
    watcher = Watcher((grpc, function_pb2, function_pb2_grpc), server.address)
    template = open(args.command, encoding="utf-8").read()
    answers = {}
    try:
        with grpc.insecure_channel(server.address, options=[("grpc.max_send_message_length", 8 << 20)]) as channel:
            stub = function_pb2_grpc.ManipulationFunctionStub(channel)
            hostile = make_command(types_pb2, template, 1)
            del hostile.properties[:]
            for _ in range(200000):
                hostile.properties.add(name="grasp", value="vacuum")
            print(f"command 1: {hostile.ByteSize()} bytes, {len(hostile.properties)} properties")
            answers[1] = send(stub, types_pb2, hostile, timeout=60)
            check(answers[1] == "received", "the hostile command is received (and fails with a result)")
            for command_id in range(2, 8):
                check(watcher.wait_for(lambda: len(watcher.results()) == command_id - 1, 30),
                      f"result {command_id - 1} arrives")
                answers[command_id] = send(stub, types_pb2, make_command(types_pb2, template, command_id))
            check(watcher.wait_for(lambda: len(watcher.results()) == 7, 30), "all 7 results arrive")
        first = watcher.results(1)[0]
        size = first.ByteSize()
        print(f"result 1: {len(first.errors)} errors, {size} bytes; last error: {first.errors[-1].message!r}")
        check(not first.success and len(first.errors) <= 50 and size < 256 * 1024, "the result is bounded")
        check(first.errors[-1].message.endswith("more errors"), "the rest is summarised")
        check_exactly_one(watcher, answers)
        journal_bytes = os.path.getsize(os.path.join(tmp, "journal"))
        print(f"journal: {journal_bytes} bytes")
        check(journal_bytes < 1 << 20, "no oversized record in the journal")
    finally:
        watcher.close()
        server.stop()
    print("PASSED")


def journal_records(path):
    """The journal's lines; asserts that each one is whole (ends in a newline) and well-formed."""
    with open(path, "rb") as f:
        data = f.read()
    check(data.endswith(b"\n"), "the journal ends with a whole record")
    lines = data.decode("utf-8").splitlines()
    for line in lines[1:]:
        kind, rest = line[0], line[2:]
        check(kind in "CWRAN", f"a known record: {line[:60]!r}")
        if kind == "R":
            json.loads(rest.split(" ", 1)[1])
    return lines


def disk_full(args, tmp):
    grpc, function_pb2, function_pb2_grpc, types_pb2 = load_stubs(args.pythonpath)
    journal = os.path.join(tmp, "journal")
    server = Server(args.server, journal, free_port(), 300)
    server.start()
    watcher = Watcher((grpc, function_pb2, function_pb2_grpc), server.address)
    template = open(args.command, encoding="utf-8").read()
    answers = {}

    def limit(size):
        subprocess.run(["prlimit", "--pid", str(server.process.pid), f"--fsize={size}:"], check=True)  # the soft limit only

    try:
        with grpc.insecure_channel(server.address) as channel:
            stub = function_pb2_grpc.ManipulationFunctionStub(channel)
            answers[1] = send(stub, types_pb2, make_command(types_pb2, template, 1))
            check(answers[1] == "received", "command 1 received")
            check(watcher.wait_for(lambda: watcher.results(1), 10), "result 1")
            answers[2] = send(stub, types_pb2, make_command(types_pb2, template, 2))
            check(answers[2] == "received", "command 2 received")
            limit(os.path.getsize(journal) + 20)  # the disk fills up while command 2 works
            check(watcher.wait_for(lambda: watcher.results(2), 10), "result 2 is delivered although not on disk")
            for command_id in (3, 4):
                answers[command_id] = send(stub, types_pb2, make_command(types_pb2, template, command_id))
                print(f"command {command_id} on a full disk: {answers[command_id]}")
                check(answers[command_id].startswith("fatalError: not accepted: the result journal cannot be "
                                                     "written (cannot write journal"), "refused with the reason")
            records = journal_records(journal)
            check(not any(r.startswith("R ") and '"commandId":2' in r for r in records), "result 2 not on disk")
            limit("unlimited")  # room again
            answers[5] = send(stub, types_pb2, make_command(types_pb2, template, 5))
            check(answers[5] == "received", "accepted again once the journal has room")
            check(watcher.wait_for(lambda: watcher.results(5), 10), "result 5")
        server.kill()
        records = journal_records(journal)
        print(f"journal after the kill: {len(records)} whole records")
        check(sum(r.startswith("R ") for r in records) == 3, "results 1, 2 and 5 are on disk")
        check(sum(r.startswith("A ") for r in records) >= 2, "the acknowledgements kept in memory were written")
        server.start()  # a restart after the full disk works without hand edits
        time.sleep(0.5)
        check_exactly_one(watcher, answers)
        log = "".join(server.log)
        print("server log:\n" + log)
        check("work commands refused until the journal can be written" in log, "the failure is logged")
        check("is writable again" in log, "the recovery is logged")
    finally:
        watcher.close()
        server.stop()
    print("PASSED")


def disk_full_tmpfs(args, tmp):
    """The issue's own setting: the journal on a 16 KB tmpfs that fills up (ENOSPC). Needs mount rights
    (root); prints SKIPPED otherwise."""
    disk = os.path.join(tmp, "disk")
    os.makedirs(disk)
    if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=16k", "tmpfs", disk], capture_output=True).returncode:
        print("SKIPPED: cannot mount a tmpfs here (needs root)")
        return
    grpc, function_pb2, function_pb2_grpc, types_pb2 = load_stubs(args.pythonpath)
    journal = os.path.join(disk, "journal")
    server = Server(args.server, journal, free_port(), 0)
    watcher = None
    answers = {}
    try:
        server.start()
        watcher = Watcher((grpc, function_pb2, function_pb2_grpc), server.address)
        template = open(args.command, encoding="utf-8").read()
        filler = os.path.join(disk, "filler")
        fd = os.open(filler, os.O_WRONLY | os.O_CREAT)  # everything but the journal's page
        try:
            while True:
                os.write(fd, b"\0" * 512)
        except OSError:
            pass
        os.close(fd)
        with grpc.insecure_channel(server.address) as channel:
            stub = function_pb2_grpc.ManipulationFunctionStub(channel)
            command_id = 0
            while command_id < 200:
                command_id += 1
                answers[command_id] = send(stub, types_pb2, make_command(types_pb2, template, command_id))
                if answers[command_id] != "received":
                    break
                check(watcher.wait_for(lambda: watcher.results(command_id), 10), f"result {command_id}")
            print(f"command {command_id} on the full tmpfs: {answers[command_id]}")
            check("No space left on device" in answers[command_id], "refused naming the full disk")
            check(watcher.wait_for(lambda: all(watcher.results(c) for c, a in answers.items() if a == "received"),
                                   10), "every received command's result is delivered, also from memory")
            journal_records(journal)
            os.remove(filler)  # room again
            command_id += 1
            answers[command_id] = send(stub, types_pb2, make_command(types_pb2, template, command_id))
            check(answers[command_id] == "received", "accepted again once the disk has room")
            check(watcher.wait_for(lambda: watcher.results(command_id), 10), f"result {command_id}")
        server.kill()
        records = journal_records(journal)
        print(f"{command_id} commands, journal after the kill: {len(records)} whole records")
        server.start()
        time.sleep(0.5)
        check_exactly_one(watcher, answers)
    finally:
        if watcher:
            watcher.close()
        server.stop()
        subprocess.run(["umount", disk], capture_output=True)
    print("PASSED")


def concurrent(args, tmp):
    port = free_port()
    server = Server(args.server, os.path.join(tmp, "journal"), port, 120000)  # outlasts every client
    server.start()
    load = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
    try:
        clients = [subprocess.Popen([args.hcm, "client", "--server", server.address, "--timeout", "30",
                                     "send-command", args.command], stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True) for _ in range(50)]
        outcomes = {}
        for client in clients:
            out, err = client.communicate(timeout=60)
            key = out.strip() or err.strip().splitlines()[0][:100]
            outcomes[key] = outcomes.get(key, 0) + 1
        print(f"50 clients on a loaded machine ({len(load)} busy processes): {outcomes}")
        check(outcomes.get('"received"', 0) == 1 and outcomes.get('"busy"', 0) == 49, "1 received, 49 busy")
    finally:
        for p in load:
            p.kill()
        server.stop()
    print("PASSED")


def one_line_error(done, expect_exit, contains):
    lines = done.stderr.strip().splitlines()
    check(done.returncode == expect_exit, f"exit {expect_exit} (got {done.returncode})")
    check(len(lines) == 1, f"one line on stderr (got {len(lines)})")
    check(contains in lines[0], f"'{contains}' in {lines[0]!r}")
    check("terminate called" not in done.stderr, "no uncaught exception")


def wait_until_catching_sigterm(process, timeout=20.0):
    """Waits until `process` has installed its SIGTERM handler (Linux: the SigCgt mask in /proc), so that a
    SIGTERM sent next tests the handler, not how fast a loaded machine starts the program."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        with open(f"/proc/{process.pid}/status", encoding="utf-8") as f:
            caught = next((line.split()[1] for line in f if line.startswith("SigCgt:")), "0")
        if int(caught, 16) & (1 << (signal.SIGTERM - 1)):
            return
        time.sleep(0.02)
    check(False, "the process catches SIGTERM within 20 s of its start")


def stops_on_sigterm(argv, what):
    process = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    check("listening on" in line, f"{what} starts: {line!r}")
    time.sleep(0.3)
    start = time.monotonic()
    process.terminate()
    try:
        process.wait(timeout=5)
    except subprocess.TimeoutExpired:
        process.kill()
        check(False, f"{what} stops on SIGTERM")
    took = time.monotonic() - start
    print(f"{what}: stopped {took:.2f} s after SIGTERM, exit {process.returncode}")
    check(took < 1.0 and process.returncode == 0, f"{what} stops within 1 s")
    return line.strip().rsplit(" ", 1)[1]


def cli(args, tmp):
    hcm, command = args.hcm, args.command
    one_line_error(run([hcm, "client", "--tls-ca", "/nonexistent/ca.pem", "send-command", command]), 2,
                   "cannot read '/nonexistent/ca.pem'")
    one_line_error(run([hcm, "validate", tmp]), 2, f"cannot read '{tmp}': Is a directory")
    one_line_error(run([hcm, "serve", "--role", "surrounding", "--listen", "127.0.0.1:0", "--surrounding-rate",
                        "1e9", "--run-for", "5"]), 2, "the surrounding sensor measures at most once per world step")
    one_line_error(run([hcm, "serve", "--role", "function", "--listen", "127.0.0.1:99999", "--journal",
                        os.path.join(tmp, "j")]), 2, "the port must be a number from 0 to 65535, got '99999'")
    one_line_error(run([hcm, "client", "--server", "127.0.0.1:70000", "send-command", command]), 2,
                   "the port must be a number from 1 to 65535")
    one_line_error(run([hcm, "client", "send-command", command, "--bogus"]), 2, "The following argument")
    cert, key, token = make_tls(tmp)
    garbage = os.path.join(tmp, "garbage.pem")
    with open(garbage, "w", encoding="utf-8") as f:
        f.write("this is not a key\n")
    one_line_error(run([hcm, "serve", "--role", "surrounding", "--listen", "127.0.0.1:0", "--tls-cert", cert,
                        "--tls-key", garbage, "--token-file", token, "--run-for", "5"]), 2,
                   f"the TLS key file '{garbage}' holds no usable PEM private key")
    # A wrong token: watch-results stops at once saying so, instead of retrying silently forever.
    server = subprocess.Popen([args.server, "--listen", "127.0.0.1:0", "--journal", os.path.join(tmp, "tls-journal"),
                               "--run-for", "60", "--tls-cert", cert, "--tls-key", key, "--token-file", token],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        address = server.stdout.readline().strip().rsplit(" ", 1)[1]
        wrong = os.path.join(tmp, "wrong-token")
        with open(wrong, "w", encoding="utf-8") as f:
            f.write("not-the-token\n")
        tls = ["--server", address, "--tls-ca", cert, "--tls-server-name", "localhost"]
        started = time.monotonic()
        one_line_error(run([hcm, "client", *tls, "--token-file", wrong, "watch-results"], timeout=20), 1,
                       "the bearer token was not accepted")
        print(f"watch-results with a wrong token gave up after {time.monotonic() - started:.2f} s")
        done = run([hcm, "client", *tls, "--token-file", token, "send-command", command])
        check(done.returncode == 0, "the right token is accepted")
    finally:
        server.terminate()
        server.wait(timeout=10)
    # Every process stops on SIGTERM within 1 s: the served roles, a function with a command running, a watcher.
    for role in ("work-detection", "discharge-detection", "surrounding", "ws", "function"):
        stops_on_sigterm([hcm, "serve", "--role", role, "--listen", "127.0.0.1:0", "--journal",
                          os.path.join(tmp, "journal-" + role)], f"hcm serve --role {role}")
    busy = subprocess.Popen([args.server, "--listen", "127.0.0.1:0", "--journal", os.path.join(tmp, "busy-journal"),
                             "--run-for", "60", "--work-ms", "60000"], stdout=subprocess.PIPE, text=True)
    address = busy.stdout.readline().strip().rsplit(" ", 1)[1]
    check(run([hcm, "client", "--server", address, "send-command", command]).returncode == 0, "a long command runs")
    watcher = subprocess.Popen([hcm, "client", "--server", address, "watch-results"], stdout=subprocess.PIPE, text=True)
    wait_until_catching_sigterm(watcher)
    time.sleep(0.5)
    for process, what in ((watcher, "hcm client watch-results"), (busy, "function server with a command running")):
        start = time.monotonic()
        process.terminate()
        process.wait(timeout=10)
        took = time.monotonic() - start
        print(f"{what}: stopped {took:.2f} s after SIGTERM, exit {process.returncode}")
        check(took < 1.0 and process.returncode == 0, f"{what} stops within 1 s")
    print("PASSED")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", choices=["kill9", "oversized", "disk-full", "disk-full-tmpfs", "concurrent", "cli"])
    parser.add_argument("--server", required=True)
    parser.add_argument("--hcm", required=True)
    parser.add_argument("--pythonpath", required=True)
    parser.add_argument("--command", required=True)
    args = parser.parse_args()
    scenarios = {"kill9": kill9, "oversized": oversized, "disk-full": disk_full, "disk-full-tmpfs": disk_full_tmpfs,
                 "concurrent": concurrent, "cli": cli}
    with tempfile.TemporaryDirectory(prefix="hcm-faults-") as tmp:
        scenarios[args.scenario](args, tmp)


if __name__ == "__main__":
    main()
