"""A board on a serial port (pyserial) as the stream `session.Link` speaks over: the NUCLEO image's
USART2 on the ST-LINK virtual COM port (921,600 baud, 8N1), or a lockstep image in QEMU with its
UART on a pseudo-terminal (`-chardev pty`).

`SerialStream` gives pyserial's port the four socket calls `Link` makes (`sendall`, `recv`,
`settimeout`, `gettimeout`), with a socket's meaning: `recv` waits up to the timeout for at least
one byte and raises `socket.timeout` when none came; a port that goes away (a cable pulled, QEMU
killed) raises `SessionError` naming it."""

import socket

import serial  # pyserial

# The NUCLEO image's baud rate (boards/nucleo-f446re: USART2, 921,600 baud 8N1).
DEFAULT_BAUD = 921_600


class PortError(OSError):
    """The port could not be opened, or failed while in use: `str(e)` names it and what to check."""


class SerialStream:
    """One serial port, opened exclusively, raw 8N1, its input emptied first."""

    def __init__(self, port: str, baud: int = DEFAULT_BAUD, timeout: float = 3.0) -> None:
        self.port = port
        try:
            self.ser = serial.Serial(port, baud, timeout=timeout, write_timeout=timeout, exclusive=True)
        except serial.SerialException as e:
            raise PortError(f"cannot open serial port {port}: {e}") from None
        self.ser.reset_input_buffer()

    def sendall(self, data: bytes) -> None:
        try:
            self.ser.write(data)
        except serial.SerialTimeoutException:
            raise socket.timeout(f"{self.port}: write timed out") from None
        except serial.SerialException as e:
            raise PortError(f"{self.port} failed: {e} (cable pulled or board reset?)") from None

    def recv(self, n: int) -> bytes:
        try:
            first = self.ser.read(1)
            if not first:
                raise socket.timeout(f"{self.port}: nothing within {self.ser.timeout} s")
            return first + self.ser.read(min(max(n - 1, 0), self.ser.in_waiting))
        except serial.SerialException as e:
            raise PortError(f"{self.port} failed: {e} (cable pulled or board reset?)") from None

    def settimeout(self, t: float) -> None:
        self.ser.timeout = t

    def gettimeout(self) -> float:
        return self.ser.timeout

    def close(self) -> None:
        self.ser.close()

    def __enter__(self) -> "SerialStream":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
