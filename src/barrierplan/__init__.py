"""barrierplan: temporal-logic missions to barrier-certified hybrid controllers.

Pipeline (DESIGN.md): ``spec`` → ``abstraction`` → ``discrete`` → ``controllers`` →
``simulation`` → ``report``; ``pipeline`` chains the stages and ``cli`` parses arguments.
"""

__version__ = "0.1.0"
