#!/usr/bin/env python3
"""Test driver: starts tests' function server (transport_test_server) on a free loopback port, runs one
client scenario against it and checks its output. Bounded: every wait has a timeout; the server is stopped
(SIGTERM, then killed) whatever happens.

  run_against_server.py SERVER_BINARY SCENARIO [ARGS...]
  scenarios: python-upper-app PYTHONPATH EXAMPLE COMMAND_JSON
             python-upper-app-tls PYTHONPATH EXAMPLE COMMAND_JSON   (self-signed cert + token, via openssl)
             hcm-client HCM_BINARY COMMAND_JSON
"""
import json
import os
import subprocess
import sys
import tempfile


def start_server(binary, journal, extra=()):
    server = subprocess.Popen([binary, "--listen", "127.0.0.1:0", "--journal", journal, "--run-for", "60", *extra],
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    line = server.stdout.readline()  # "hcm serve: function listening on 127.0.0.1:NNNN"
    if "listening on " not in line:
        server.kill()
        sys.exit(f"server did not start: {line!r}")
    return server, line.strip().rsplit(" ", 1)[1]


def run(argv, env=None):
    done = subprocess.run(argv, capture_output=True, text=True, timeout=30, env=env)
    print("$", " ".join(argv), "->", done.returncode)
    print(done.stdout, end="")
    print(done.stderr, end="", file=sys.stderr)
    return done


def check(condition, what):
    if not condition:
        sys.exit("FAILED: " + what)


def main():
    binary, scenario, rest = sys.argv[1], sys.argv[2], sys.argv[3:]
    with tempfile.TemporaryDirectory() as tmp:
        extra, client_args = [], []
        if scenario == "python-upper-app-tls":
            cert, key, token = (os.path.join(tmp, n) for n in ("cert.pem", "key.pem", "token"))
            subprocess.run(["openssl", "req", "-x509", "-newkey", "rsa:2048", "-nodes", "-days", "1",
                            "-subj", "/CN=localhost", "-addext", "subjectAltName=DNS:localhost,IP:127.0.0.1",
                            "-keyout", key, "-out", cert], check=True, capture_output=True, timeout=30)
            with open(token, "w", encoding="utf-8") as f:
                f.write("py-token-42\n")
            extra = ["--tls-cert", cert, "--tls-key", key, "--token-file", token]
            client_args = ["--tls-ca", cert, "--tls-server-name", "localhost", "--token-file", token]
        server, address = start_server(binary, os.path.join(tmp, "journal"), extra)
        try:
            if scenario in ("python-upper-app", "python-upper-app-tls"):
                pythonpath, example, command = rest
                env = dict(os.environ, PYTHONPATH=pythonpath)
                if client_args:
                    # Without the token the server refuses the call.
                    refused = run([sys.executable, example, "--server", address, "--timeout", "10",
                                   *client_args[:4], command], env)
                    check(refused.returncode == 2 and "UNAUTHENTICATED" in refused.stderr,
                          "a call without the token is refused")
                done = run([sys.executable, example, "--server", address, "--timeout", "20", *client_args,
                            command], env)
                check(done.returncode == 0, "upper_app.py exit 0")
                lines = done.stdout.splitlines()
                check(lines[0] == '"received"', "first line is the response")
                result = json.loads(lines[1])
                expected_id = json.load(open(command))["commandId"]
                check(result["commandId"] == expected_id and result["success"] is True, "the command's result")
            elif scenario == "hcm-client":
                hcm, command = rest
                for _ in range(3):
                    done = run([hcm, "client", "--server", address, "send-command", command])
                    check(done.returncode == 0 and done.stdout.strip() == '"received"', "send-command received")
                    # One command at a time: wait for its result before the next.
                    watched = run([hcm, "client", "--server", address, "watch-results", "--count", "1"])
                    check(watched.returncode == 0, "watch-results exit 0")
                    result = json.loads(watched.stdout)
                    check(result["success"] is True, "a successful result")
                # Every result was printed once and acknowledged: nothing is left.
                busy_free = run([hcm, "client", "--server", address, "send-command", command])
                check(busy_free.returncode == 0, "idle again")
                watched = run([hcm, "client", "--server", address, "watch-results", "--count", "1"])
                check(len(watched.stdout.splitlines()) == 1, "exactly one line for --count 1")
                bad = run([hcm, "client", "--server", "127.0.0.1:1", "--timeout", "2", "send-command", command])
                check(bad.returncode == 1 and "unavailable" in bad.stderr, "unreachable server: exit 1, unavailable")
            else:
                sys.exit(f"unknown scenario {scenario}")
        finally:
            server.terminate()
            try:
                server.wait(timeout=10)
            except subprocess.TimeoutExpired:
                server.kill()
    print("PASSED")


if __name__ == "__main__":
    main()
