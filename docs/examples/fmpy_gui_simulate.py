"""Drive FMPy's GUI: open an FMU, set the stop time, press Simulate, print the last value of a variable.

Usage (docs/INTEROP.md, section 1.4)::

    python docs/examples/fmpy_gui_simulate.py fmus/Environment.fmu 5 U

Without a display: QT_QPA_PLATFORM=offscreen; as root also QTWEBENGINE_CHROMIUM_FLAGS=--no-sandbox.
"""
import sys
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import QApplication
from fmpy.gui.MainWindow import MainWindow

fmu, stop, variable = sys.argv[1], sys.argv[2], sys.argv[3]
app = QApplication(sys.argv[:1])
window = MainWindow()
window.load(fmu)
window.stopTimeLineEdit.setText(stop)

def poll():
    thread = window.simulationThread
    if thread is None and getattr(window, "result", None) is not None:
        result = window.result
        print(f"{fmu}: {len(result)} rows to t = {result['time'][-1]:g} s, {variable} = {result[variable][-1]:.6g}")
        app.quit()
        return
    QTimer.singleShot(200, poll)

def start():
    window.ui.actionSimulate.trigger()  # the toolbar's Simulate button
    poll()

QTimer.singleShot(500, start)
QTimer.singleShot(60000, lambda: (print("timeout: the simulation did not finish within 60 s"), app.exit(1)))
sys.exit(app.exec())
