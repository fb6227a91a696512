#!/usr/bin/env python3
"""A minimal upper application in Python for hcm's gRPC interface (transport/proto/hcm/v1).

It sends one work command, prints the WorkCommandResponse, then waits on the result stream for that command's
WorkResult, acknowledges it (so the server does not send it again) and prints it as one JSON line.

The work command is read in hcm's interface JSON (docs/interface.md): its field names are the proto3 JSON names
of hcm.v1.WorkCommand, so google.protobuf.json_format reads it as it is. json_format is as strict as hcm's codec:
a name repeated in one object, bytes after the value (a NUL included) and a byte order mark are refused by
both (docs/interface.md, "Decoding and validation"); this program then prints the reason and exits 2.

Uses Debian's python3-grpcio and python3-protobuf; the stubs (hcm/v1/*_pb2.py, *_pb2_grpc.py) are generated at
build time into <build>/transport/python, which must be on PYTHONPATH.

  PYTHONPATH=build/transport/python python3 transport/examples/upper_app.py \
      --server 127.0.0.1:50051 datasets/interface/work_command.json
  (beyond loopback add --tls-ca CERT.pem [--tls-server-name NAME] --token-file TOKEN)

Exit status: 0 when the command was received and its result arrived (whatever the result says), 1 when the
command was refused (busy / fatalError) or no result came within --timeout seconds, 2 on a transport error or
an unreadable command file.
"""
import argparse
import json
import sys

import grpc
from google.protobuf import json_format

from hcm.v1 import function_pb2, function_pb2_grpc, types_pb2

RESPONSE_NAMES = {
    types_pb2.WORK_COMMAND_RESPONSE_RECEIVED: "received",
    types_pb2.WORK_COMMAND_RESPONSE_BUSY: "busy",
    types_pb2.WORK_COMMAND_RESPONSE_FATAL_ERROR: "fatalError",
}


def result_as_json(result):
    """The WorkResult in the interface codec's shape (cycleTime in s, errors omitted when empty)."""
    out = {"commandId": result.command_id, "success": result.success, "cycleTime": result.cycle_time}
    if result.errors:
        out["errors"] = [{"subsystemId": e.subsystem_id, "message": e.message} for e in result.errors]
    return json.dumps(out, sort_keys=True)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("command", help="work command JSON file")
    parser.add_argument("--server", default="127.0.0.1:50051")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds to wait for the result")
    parser.add_argument("--tls-ca", help="PEM root certificate of the server: use TLS")
    parser.add_argument("--tls-server-name", help="name in the server certificate, if not the host")
    parser.add_argument("--token-file", help="file whose first line is the bearer token")
    args = parser.parse_args()

    try:
        with open(args.command, encoding="utf-8") as f:
            command = json_format.Parse(f.read(), types_pb2.WorkCommand())
    except (OSError, UnicodeDecodeError, json_format.ParseError) as error:
        print(f"upper_app: {args.command}: {error}", file=sys.stderr)
        return 2

    metadata = []
    if args.token_file:
        with open(args.token_file, encoding="utf-8") as f:
            metadata.append(("authorization", "Bearer " + f.readline().strip()))
    if args.tls_ca:
        with open(args.tls_ca, "rb") as f:
            credentials = grpc.ssl_channel_credentials(root_certificates=f.read())
        options = [("grpc.ssl_target_name_override", args.tls_server_name)] if args.tls_server_name else []
        channel = grpc.secure_channel(args.server, credentials, options=options)
    else:
        channel = grpc.insecure_channel(args.server)

    with channel:
        stub = function_pb2_grpc.ManipulationFunctionStub(channel)
        # Open the result stream first, so that the result cannot slip by between send and watch (it would
        # not be lost anyway: the server journals it until acknowledged).
        stream = stub.WatchWorkResults(function_pb2.WatchWorkResultsRequest(), timeout=args.timeout,
                                       metadata=metadata)
        try:
            reception = stub.SendWorkCommand(command, timeout=5.0, metadata=metadata)
        except grpc.RpcError as error:
            print(f"upper_app: {error.code().name}: {error.details()}", file=sys.stderr)
            return 2
        print(json.dumps(RESPONSE_NAMES.get(reception.response, "unspecified")))
        if reception.message:
            print(reception.message, file=sys.stderr)
        if reception.response != types_pb2.WORK_COMMAND_RESPONSE_RECEIVED:
            return 1
        try:
            for delivery in stream:
                result = delivery.result
                if result.command_id != command.command_id:
                    continue  # another command's result: left for whoever waits for it
                stub.AcknowledgeWorkResult(
                    function_pb2.AcknowledgeWorkResultRequest(command_id=result.command_id), timeout=5.0,
                    metadata=metadata)
                print(result_as_json(result))
                return 0
        except grpc.RpcError as error:
            if error.code() == grpc.StatusCode.DEADLINE_EXCEEDED:
                print(f"upper_app: no result for command {command.command_id} within {args.timeout} s",
                      file=sys.stderr)
                return 1
            print(f"upper_app: {error.code().name}: {error.details()}", file=sys.stderr)
            return 2
        finally:
            stream.cancel()
    return 1


if __name__ == "__main__":
    sys.exit(main())
